/*---------------------------------------------------------------------------*\
Class
    Foam::forceModels::ErgunWenYuDrag

Description
    Gidaspow (1994) drag (paper eq 7-10): Ergun below switchFraction of the
    fluid fraction, Wen-Yu above, per particle F = k_d (u - v) with u the
    interstitial fluid velocity. The fluid side treats it semi-implicitly
    through Ksl and Us. Equations and normalisation: docs/models.md.

Usage
    \verbatim
    ErgunWenYuDragProps
    {
        switchFraction          0.8;    // alpha_f of the Ergun/Wen-Yu switch
        newtonDragCoefficient   0.44;   // C_d above Re = 1000
        blendWidth              0;      // 0: the paper's jump; > 0: linear blend width
    }
    \endverbatim

SourceFiles
    ErgunWenYuDrag.C

\*---------------------------------------------------------------------------*/

#ifndef forceModels_ErgunWenYuDrag_H
#define forceModels_ErgunWenYuDrag_H

#include "forceModel.H"

namespace Foam
{
namespace forceModels
{

class ErgunWenYuDrag
:
    public forceModel
{
public:

    TypeName("ErgunWenYuDrag");

    ErgunWenYuDrag(const dictionary& couplingDict, const fvMesh& mesh, coupling::ForceSet& forces);
};

} // End namespace forceModels
} // End namespace Foam

#endif

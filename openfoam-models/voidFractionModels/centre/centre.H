/*---------------------------------------------------------------------------*\
Class
    Foam::voidFractionModels::centre

Description
    Particle centroid method (PCM): each particle's volume goes to the cell
    that holds its centre, alpha_f = 1 - sum(V_p)/V_c, bounded below by
    alphaMin; the solid volume cut off there is counted and reported.
    Breaks down for particles larger than about 0.2 cell sizes
    (paper section 1.3): use it as the stock reference.

Usage
    \verbatim
    voidFractionModel centre;
    centreProps
    {
        alphaMin    0.3;    // lower bound of the fluid fraction, (0, 1)
    }
    \endverbatim

SourceFiles
    centre.C

\*---------------------------------------------------------------------------*/

#ifndef voidFractionModels_centre_H
#define voidFractionModels_centre_H

#include "voidFractionModel.H"

namespace Foam
{
namespace voidFractionModels
{

class centre
:
    public voidFractionModel
{
    rust::Box<coupling::Voidage> model_;

public:

    TypeName("centre");

    centre(const dictionary& couplingDict, const fvMesh& mesh);

    voidageTotals compute
    (
        const particleSlots& particles,
        volScalarField& voidfraction,
        scalarField& particleVoidfraction
    ) override;
};

} // End namespace voidFractionModels
} // End namespace Foam

#endif

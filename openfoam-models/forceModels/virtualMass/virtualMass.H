/*---------------------------------------------------------------------------*\
Class
    Foam::forceModels::virtualMass

Description
    Added (virtual) mass F = C_vm rho_f V_p (Du/Dt - dv/dt) (paper eq 12,
    with the physical sign; the paper prints the opposite one).

Usage
    \verbatim
    virtualMassProps
    {
        coefficient     0.5;    // C_vm, 0.5 for a sphere
    }
    \endverbatim

SourceFiles
    virtualMass.C

\*---------------------------------------------------------------------------*/

#ifndef forceModels_virtualMass_H
#define forceModels_virtualMass_H

#include "forceModel.H"

namespace Foam
{
namespace forceModels
{

class virtualMass
:
    public forceModel
{
public:

    TypeName("virtualMass");

    virtualMass(const dictionary& couplingDict, const fvMesh& mesh, coupling::ForceSet& forces);
};

} // End namespace forceModels
} // End namespace Foam

#endif

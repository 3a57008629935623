/*---------------------------------------------------------------------------*\
Class
    Foam::forceModels::pressureGradient

Description
    Pressure-gradient force F = -V_p grad p (paper eq 11), with p the
    pressure less its hydrostatic part (the Archimedes model adds that).

Usage
    \verbatim
    forceModels (... pressureGradient ...);
    \endverbatim

SourceFiles
    pressureGradient.C

\*---------------------------------------------------------------------------*/

#ifndef forceModels_pressureGradient_H
#define forceModels_pressureGradient_H

#include "forceModel.H"

namespace Foam
{
namespace forceModels
{

class pressureGradient
:
    public forceModel
{
public:

    TypeName("pressureGradient");

    pressureGradient(const dictionary& couplingDict, const fvMesh& mesh, coupling::ForceSet& forces);
};

} // End namespace forceModels
} // End namespace Foam

#endif

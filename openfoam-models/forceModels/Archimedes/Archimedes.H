/*---------------------------------------------------------------------------*\
Class
    Foam::forceModels::Archimedes

Description
    Buoyancy from the hydrostatic pressure that the solver's modified
    pressure leaves out: F = -rho_f V_p g, with g from constant/g.

Usage
    \verbatim
    forceModels (... Archimedes ...);
    \endverbatim

SourceFiles
    Archimedes.C

\*---------------------------------------------------------------------------*/

#ifndef forceModels_Archimedes_H
#define forceModels_Archimedes_H

#include "forceModel.H"

namespace Foam
{
namespace forceModels
{

class Archimedes
:
    public forceModel
{
public:

    TypeName("Archimedes");

    Archimedes(const dictionary& couplingDict, const fvMesh& mesh, coupling::ForceSet& forces);
};

} // End namespace forceModels
} // End namespace Foam

#endif

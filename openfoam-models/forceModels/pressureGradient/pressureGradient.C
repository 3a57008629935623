#include "pressureGradient.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"


namespace Foam
{
namespace forceModels
{
    defineTypeNameAndDebug(pressureGradient, 0);
    addToRunTimeSelectionTable(forceModel, pressureGradient, dictionary);
}
}


Foam::forceModels::pressureGradient::pressureGradient
(
    const dictionary& couplingDict,
    const fvMesh& mesh,
    coupling::ForceSet& forces
)
{
    forces.add_pressure_gradient();
}

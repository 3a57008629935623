#include "Archimedes.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"
#include "gravityMeshObject.H"

namespace Foam
{
namespace forceModels
{
    defineTypeNameAndDebug(Archimedes, 0);
    addToRunTimeSelectionTable(forceModel, Archimedes, dictionary);
}
}


Foam::forceModels::Archimedes::Archimedes
(
    const dictionary& couplingDict,
    const fvMesh& mesh,
    coupling::ForceSet& forces
)
{
    const meshObjects::gravity& g = meshObjects::gravity::New(mesh.time());
    const vector& gv = g.value();
    checkedSetup(couplingDict, [&] { forces.add_archimedes({gv.x(), gv.y(), gv.z()}); });
}

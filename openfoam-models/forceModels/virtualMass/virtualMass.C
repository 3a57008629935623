#include "virtualMass.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"


namespace Foam
{
namespace forceModels
{
    defineTypeNameAndDebug(virtualMass, 0);
    addToRunTimeSelectionTable(forceModel, virtualMass, dictionary);
}
}


Foam::forceModels::virtualMass::virtualMass
(
    const dictionary& couplingDict,
    const fvMesh& mesh,
    coupling::ForceSet& forces
)
{
    // Its one keyword has a default, so the dictionary may be left out.
    const dictionary props(couplingDict.subOrEmptyDict("virtualMassProps"));
    checkKeywords(props, {"coefficient"});
    const scalar coefficient = props.getOrDefault<scalar>("coefficient", 0.5);
    checkedSetup(props, [&] { forces.add_virtual_mass(coefficient); });
}

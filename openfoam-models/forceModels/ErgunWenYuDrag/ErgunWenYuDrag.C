#include "ErgunWenYuDrag.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"


namespace Foam
{
namespace forceModels
{
    defineTypeNameAndDebug(ErgunWenYuDrag, 0);
    addToRunTimeSelectionTable(forceModel, ErgunWenYuDrag, dictionary);
}
}


Foam::forceModels::ErgunWenYuDrag::ErgunWenYuDrag
(
    const dictionary& couplingDict,
    const fvMesh& mesh,
    coupling::ForceSet& forces
)
{
    // Every keyword has a default, so the dictionary may be left out.
    const dictionary props(couplingDict.subOrEmptyDict("ErgunWenYuDragProps"));
    checkKeywords(props, {"switchFraction", "newtonDragCoefficient", "blendWidth"});
    const scalar switchFraction = props.getOrDefault<scalar>("switchFraction", 0.8);
    const scalar newtonCd = props.getOrDefault<scalar>("newtonDragCoefficient", 0.44);
    const scalar blendWidth = props.getOrDefault<scalar>("blendWidth", 0);
    checkedSetup(props, [&] { forces.add_ergun_wen_yu_drag(switchFraction, newtonCd, blendWidth); });
}

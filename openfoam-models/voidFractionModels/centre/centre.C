#include "centre.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"

namespace Foam
{
namespace voidFractionModels
{
    defineTypeNameAndDebug(centre, 0);
    addToRunTimeSelectionTable(voidFractionModel, centre, dictionary);
}
}


namespace
{
    rust::Box<coupling::Voidage> makeCentre(const Foam::dictionary& props)
    {
        Foam::checkKeywords(props, {"alphaMin"});
        const Foam::scalar alphaMin = Foam::requiredScalar(props, "alphaMin", "(0, 1)");
        return Foam::checkedSetup(props, [&] { return coupling::new_centre_voidage(alphaMin); });
    }
}


Foam::voidFractionModels::centre::centre
(
    const dictionary& couplingDict,
    const fvMesh& mesh
)
:
    voidFractionModel(mesh),
    model_(makeCentre(couplingDict.subOrEmptyDict("centreProps")))
{}


Foam::voidageTotals Foam::voidFractionModels::centre::compute
(
    const particleSlots& particles,
    volScalarField& voidfraction,
    scalarField& particleVoidfraction
)
{
    const voidageTotals totals = checkedStep("centre voidage", [&]
    {
        return model_->compute
        (
            particles.positionSlice(), particles.radiusSlice(), particles.cellSlice(),
            flat(mesh_.C().primitiveField()), flat(mesh_.V().field()),
            flatMutable(voidfraction.primitiveFieldRef()), flatMutable(particleVoidfraction)
        );
    });
    voidfraction.correctBoundaryConditions();
    return totals;
}

#include "voidFractionModel.H"
#include "modelSelection.H"

namespace Foam
{
    defineTypeNameAndDebug(voidFractionModel, 0);
    defineRunTimeSelectionTable(voidFractionModel, dictionary);
}


Foam::voidFractionModel::voidFractionModel(const fvMesh& mesh)
:
    mesh_(mesh)
{}


Foam::autoPtr<Foam::voidFractionModel> Foam::voidFractionModel::New
(
    const dictionary& couplingDict,
    const fvMesh& mesh
)
{
    const word modelType
    (
        requiredModelName(couplingDict, "voidFractionModel", dictionaryConstructorTablePtr_->sortedToc())
    );
    Info<< "Selecting voidFractionModel " << modelType << endl;

    auto cstrIter = dictionaryConstructorTablePtr_->cfind(modelType);
    if (!cstrIter.found())
    {
        unknownModel(couplingDict, "voidFractionModel", modelType, dictionaryConstructorTablePtr_->sortedToc());
    }
    return autoPtr<voidFractionModel>(cstrIter()(couplingDict, mesh));
}

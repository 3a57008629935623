#include "forceModel.H"
#include "modelSelection.H"

namespace Foam
{
    defineTypeNameAndDebug(forceModel, 0);
    defineRunTimeSelectionTable(forceModel, dictionary);
}


Foam::autoPtr<Foam::forceModel> Foam::forceModel::New
(
    const word& modelType,
    const dictionary& couplingDict,
    const fvMesh& mesh,
    coupling::ForceSet& forces
)
{
    auto cstrIter = dictionaryConstructorTablePtr_->cfind(modelType);
    if (!cstrIter.found())
    {
        unknownModel(couplingDict, "forceModels", modelType, dictionaryConstructorTablePtr_->sortedToc());
    }
    return autoPtr<forceModel>(cstrIter()(couplingDict, mesh, forces));
}


Foam::PtrList<Foam::forceModel> Foam::forceModel::NewList
(
    const dictionary& couplingDict,
    const fvMesh& mesh,
    coupling::ForceSet& forces
)
{
    const wordList names
    (
        couplingDict.found("forceModels") ? couplingDict.get<wordList>("forceModels") : wordList()
    );
    if (names.empty())
    {
        FatalIOErrorInFunction(couplingDict)
            << "forceModels in " << couplingDict.name() << " is missing or empty: list at least one of "
            << dictionaryConstructorTablePtr_->sortedToc() << exit(FatalIOError);
    }
    forAll(names, i)
    {
        if (names.find(names[i]) != i)
        {
            FatalIOErrorInFunction(couplingDict)
                << "forceModels " << names << " in " << couplingDict.name() << " lists "
                << names[i] << " twice: each entry adds its force once more. List each of "
                << dictionaryConstructorTablePtr_->sortedToc() << " at most once"
                << exit(FatalIOError);
        }
    }
    PtrList<forceModel> models(names.size());
    forAll(names, i)
    {
        Info<< "Selecting forceModel " << names[i] << endl;
        models.set(i, New(names[i], couplingDict, mesh, forces));
    }
    return models;
}

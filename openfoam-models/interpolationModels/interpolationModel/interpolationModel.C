#include "interpolationModel.H"
#include "modelSelection.H"

namespace Foam
{
    defineTypeNameAndDebug(interpolationModel, 0);
    defineRunTimeSelectionTable(interpolationModel, dictionary);
}


Foam::interpolationModel::interpolationModel(const fvMesh& mesh)
:
    mesh_(mesh)
{}


Foam::autoPtr<Foam::interpolationModel> Foam::interpolationModel::New
(
    const dictionary& couplingDict,
    const fvMesh& mesh
)
{
    const word modelType
    (
        requiredModelName(couplingDict, "interpolationModel", dictionaryConstructorTablePtr_->sortedToc())
    );
    Info<< "Selecting interpolationModel " << modelType << endl;

    auto cstrIter = dictionaryConstructorTablePtr_->cfind(modelType);
    if (!cstrIter.found())
    {
        unknownModel(couplingDict, "interpolationModel", modelType, dictionaryConstructorTablePtr_->sortedToc());
    }
    return autoPtr<interpolationModel>(cstrIter()(couplingDict, mesh));
}


void Foam::interpolationModel::interpolate
(
    const UPtrList<const volVectorField>& fields,
    const particleSlots& particles,
    const UList<particleVectors>& outs
)
{
    forAll(fields, i)
    {
        interpolate(fields[i], particles, outs[i].slice());
    }
}

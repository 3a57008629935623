#include "cellValue.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"

namespace Foam
{
namespace interpolationModels
{
    defineTypeNameAndDebug(cellValue, 0);
    addToRunTimeSelectionTable(interpolationModel, cellValue, dictionary);
}
}


Foam::interpolationModels::cellValue::cellValue
(
    const dictionary& couplingDict,
    const fvMesh& mesh
)
:
    interpolationModel(mesh)
{}


void Foam::interpolationModels::cellValue::interpolate
(
    const volVectorField& field,
    const particleSlots& particles,
    rust::Slice<double> out
)
{
    checkedStep("cellValue interpolation", [&]
    {
        coupling::interpolate_cell_value_vector
        (
            particles.cellSlice(), flat(field.primitiveField()), out
        );
    });
}

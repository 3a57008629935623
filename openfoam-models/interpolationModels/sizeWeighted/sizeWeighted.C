#include "sizeWeighted.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"
#include "Pstream.H"
#include "ops.H"

namespace Foam
{
namespace interpolationModels
{
    defineTypeNameAndDebug(sizeWeighted, 0);
    addToRunTimeSelectionTable(interpolationModel, sizeWeighted, dictionary);
}
}


Foam::interpolationModels::sizeWeighted::sizeWeighted
(
    const dictionary& couplingDict,
    const fvMesh& mesh
)
:
    interpolationModel(mesh),
    model_
    (
        checkedSetup(couplingDict, [&]
        {
            return coupling::new_size_weighted(flat(mesh.C().primitiveField()));
        })
    )
{}


void Foam::interpolationModels::sizeWeighted::interpolate
(
    const volVectorField& field,
    const particleSlots& particles,
    rust::Slice<double> out
)
{
    const label width = label(coupling::size_weighted_partial_width());
    if (partial_.size() != width*particles.n)
    {
        partial_.setSize(width*particles.n);
    }
    checkedStep("sizeWeighted interpolation (partial sums)", [&]
    {
        model_->partial_sums
        (
            particles.positionSlice(), particles.radiusSlice(), particles.cellSlice(),
            flat(field.primitiveField()), flatMutable(partial_)
        );
    });
    if (Pstream::parRun())
    {
        Pstream::listCombineGather(partial_, plusEqOp<scalar>());
        Pstream::listCombineScatter(partial_);
    }
    checkedStep("sizeWeighted interpolation", [&]
    {
        model_->finish
        (
            particles.positionSlice(), particles.radiusSlice(), particles.cellSlice(),
            flat(field.primitiveField()), flat(partial_), out
        );
    });
}

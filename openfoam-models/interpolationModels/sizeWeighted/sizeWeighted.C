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
    UPtrList<const volVectorField> fields(1);
    fields.set(0, &field);
    const List<particleVectors> outs(1, particleVectors{out.data(), out.size()});
    interpolate(fields, particles, outs);
}


void Foam::interpolationModels::sizeWeighted::interpolate
(
    const UPtrList<const volVectorField>& fields,
    const particleSlots& particles,
    const UList<particleVectors>& outs
)
{
    // The bridge takes three fields (an empty slice for one not given).
    for (label first = 0; first < fields.size(); first += 3)
    {
        const label k = min(label(3), fields.size() - first);
        FixedList<rust::Slice<const double>, 3> given;
        FixedList<particleVectors, 3> out;
        for (label j = 0; j < k; ++j)
        {
            given[j] = flat(fields[first + j].primitiveField());
            out[j] = outs[first + j];
        }

        if (!Pstream::parRun())
        {
            // The whole mesh is here: no partial sums to add up over the ranks.
            checkedStep("sizeWeighted interpolation", [&]
            {
                model_->interpolate
                (
                    particles.positionSlice(), particles.radiusSlice(), particles.cellSlice(),
                    given[0], given[1], given[2],
                    out[0].slice(), out[1].slice(), out[2].slice()
                );
            });
            continue;
        }
        const label width = label(coupling::size_weighted_partial_width());
        if (partial_.size() != k*width*particles.n)
        {
            partial_.setSize(k*width*particles.n);
        }
        checkedStep("sizeWeighted interpolation (partial sums)", [&]
        {
            model_->partial_sums
            (
                particles.positionSlice(), particles.radiusSlice(), particles.cellSlice(),
                given[0], given[1], given[2], flatMutable(partial_)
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
                given[0], given[1], given[2], flat(partial_),
                out[0].slice(), out[1].slice(), out[2].slice()
            );
        });
    }
}

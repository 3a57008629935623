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
        addOtherRanksSums(particles, k*width);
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


void Foam::interpolationModels::sizeWeighted::addOtherRanksSums
(
    const particleSlots& particles,
    const label rowWidth
)
{
    // A rank sends only the rows of the slots it does not host but whose sphere holds some of
    // its centres (a non-zero sum); the host adds them to its own. The other slots' rows are
    // zero there, so this is the full sum over the ranks at the cost of the particles near
    // processor boundaries, not of every particle on every rank.
    // One list per rank, each reached slot as its index (exact in a scalar) and its row: one
    // gatherList/scatterList, not one for the indices and one for the rows.
    const label me = Pstream::myProcNo();
    const label entryWidth = rowWidth + 1;
    List<scalarList> sentOf(Pstream::nProcs());
    DynamicList<scalar> sent;
    for (label i = 0; i < particles.n; ++i)
    {
        if (particles.cells[i] >= 0) continue;
        const SubList<scalar> row(partial_, rowWidth, i*rowWidth);
        bool reached = false;
        forAll(row, m)
        {
            reached = reached || row[m] != 0;
        }
        if (!reached) continue;
        sent.append(scalar(i));
        sent.append(row);
    }
    sentOf[me].transfer(sent);
    Pstream::gatherList(sentOf);
    Pstream::scatterList(sentOf);
    forAll(sentOf, proc)
    {
        if (proc == me) continue;
        const scalarList& entries = sentOf[proc];
        for (label e = 0; e + entryWidth <= entries.size(); e += entryWidth)
        {
            const label i = label(entries[e]);
            if (particles.cells[i] < 0) continue;
            for (label m = 0; m < rowWidth; ++m)
            {
                partial_[i*rowWidth + m] += entries[e + 1 + m];
            }
        }
    }
}

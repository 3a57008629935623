#include "divided.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"
#include "Pstream.H"
#include "ops.H"

namespace Foam
{
namespace voidFractionModels
{
    defineTypeNameAndDebug(divided, 0);
    addToRunTimeSelectionTable(voidFractionModel, divided, dictionary);
}
}


namespace
{
    using namespace Foam;

    constexpr label nSatellites = 29;
    // Added to the satellite count by the rank that hosts the particle (more than the 29 points
    // any number of ranks can find).
    constexpr label hostedMark = 1 << 20;

    rust::Box<coupling::Voidage> makeDivided(const dictionary& props)
    {
        for (const word& key : props.toc())
        {
            if (key != "alphaMin")
            {
                FatalIOErrorInFunction(props)
                    << "Unknown keyword '" << key << "' in " << props.name() << nl
                    << "Valid keywords are: (alphaMin)" << exit(FatalIOError);
            }
        }
        const scalar alphaMin = requiredScalar(props, "alphaMin", "(0, 1)");
        return checkedSetup(props, [&] { return coupling::new_divided_voidage(alphaMin); });
    }
}


Foam::List<Foam::vector> Foam::voidFractionModels::divided::satelliteOffsets()
{
    const rust::Vec<double> flatOffsets = coupling::divided_satellite_offsets();
    List<vector> offsets(label(flatOffsets.size()/3));
    forAll(offsets, k)
    {
        offsets[k] = vector(flatOffsets[3*k], flatOffsets[3*k + 1], flatOffsets[3*k + 2]);
    }
    return offsets;
}


Foam::voidFractionModels::divided::divided
(
    const dictionary& couplingDict,
    const fvMesh& mesh
)
:
    voidFractionModel(mesh),
    model_(makeDivided(couplingDict.subOrEmptyDict("dividedProps"))),
    offsets_(satelliteOffsets()),
    // This rank's own box (mesh.bounds() is the global one in parallel): only particles
    // overlapping it can have satellite points here.
    bounds_(mesh.points(), false)
{
    // Built here on every rank: their construction is collective in parallel.
    (void)mesh.tetBasePtIs();
    (void)mesh.cellTree();
    if (offsets_.size() != nSatellites)
    {
        FatalErrorInFunction
            << "the Rust library gives " << offsets_.size() << " satellite points, expected "
            << nSatellites << exit(FatalError);
    }
}


Foam::label Foam::voidFractionModels::divided::walk(const point& p, label celli) const
{
    const cellList& cells = mesh_.cells();
    const vectorField& Cf = mesh_.faceCentres();
    const vectorField& Sf = mesh_.faceAreas();
    const labelUList& own = mesh_.faceOwner();
    const labelUList& nei = mesh_.faceNeighbour();
    const label nInternal = mesh_.nInternalFaces();

    for (label move = 0; move < maxWalk; ++move)
    {
        // The face whose plane the point lies furthest beyond (outward normal).
        scalar furthest = 0;
        label exitFace = -1;
        for (const label facei : cells[celli])
        {
            const scalar d = ((Sf[facei] & (p - Cf[facei]))/mag(Sf[facei]))*(own[facei] == celli ? 1 : -1);
            if (d > furthest)
            {
                furthest = d;
                exitFace = facei;
            }
        }
        if (exitFace < 0) return celli;
        // Leaving through a wall, inlet or outlet face: not in the mesh. Through a processor
        // face the point may be on the other rank, or back in this one further on: a rank's
        // part of a decomposed mesh need not be convex (decomposePar's scotch or manual
        // methods), and a point left there, found by no rank, put its share in the host cell.
        if (exitFace >= nInternal)
        {
            return mesh_.boundaryMesh()[mesh_.boundaryMesh().whichPatch(exitFace)].coupled()
                ? leftThroughProcessorFace : -1;
        }
        celli = (own[exitFace] == celli ? nei[exitFace] : own[exitFace]);
    }
    return mesh_.findCell(p, polyMesh::CELL_TETS);
}


Foam::label Foam::voidFractionModels::divided::locatePoint
(
    const point& p,
    label cached,
    label host
) const
{
    const label start = cached >= 0 ? cached : host;
    const label walked = start >= 0 ? walk(p, start) : leftThroughProcessorFace;
    if (walked != leftThroughProcessorFace) return walked;
    // A particle hosted on another rank, a point not found here last step, or a walk that
    // reached a processor face: the octree is asked only for a point inside this rank's box
    // (no cell of the rank lies outside it), so the same cells. Before, every point of a
    // particle hosted elsewhere went to the octree at every step: on the OpenFOAM-mesh
    // report's 2-rank pipe (tools/voidage_accuracy_openfoam.py) a call took 2764 us against
    // 865 us serial; now about 500 us.
    return bounds_.contains(p) ? mesh_.findCell(p, polyMesh::CELL_TETS) : -1;
}


Foam::voidageTotals Foam::voidFractionModels::divided::compute
(
    const particleSlots& particles,
    volScalarField& voidfraction,
    scalarField& particleVoidfraction
)
{
    const label n = particles.n;
    if (satelliteCells_.size() != nSatellites*n)
    {
        satelliteCells_.setSize(nSatellites*n, -1);
        found_.setSize(Pstream::parRun() ? n : 0, 0);
    }

    for (label i = 0; i < n; ++i)
    {
        const scalar r = particles.radii[i];
        label* cells = satelliteCells_.data() + nSatellites*i;
        const point x(particles.positions[3*i], particles.positions[3*i + 1], particles.positions[3*i + 2]);
        const bool near =
            r > 0
         && x.x() + r >= bounds_.min().x() && x.x() - r <= bounds_.max().x()
         && x.y() + r >= bounds_.min().y() && x.y() - r <= bounds_.max().y()
         && x.z() + r >= bounds_.min().z() && x.z() - r <= bounds_.max().z();
        label count = 0;
        for (label k = 0; k < nSatellites; ++k)
        {
            cells[k] = near ? locatePoint(x + r*offsets_[k], cells[k], particles.cells[i]) : -1;
            if (cells[k] >= 0) ++count;
        }
        // The rank hosting the particle (exactly one, or none if it is outside the mesh)
        // marks it, so that one sum over the ranks gives both the count and that it is hosted.
        if (found_.size()) found_[i] = count + (particles.cells[i] >= 0 ? hostedMark : 0);
    }
    if (Pstream::parRun())
    {
        Pstream::listCombineGather(found_, plusEqOp<label>());
        Pstream::listCombineScatter(found_);
        for (label& f : found_)
        {
            f = f >= hostedMark ? f - hostedMark : -1;
        }
    }

    const voidageTotals totals = checkedStep("divided voidage", [&]
    {
        return model_->compute_divided
        (
            particles.positionSlice(), particles.radiusSlice(), particles.cellSlice(),
            flat(mesh_.V().field()),
            {satelliteCells_.cdata(), size_t(satelliteCells_.size())},
            {found_.cdata(), size_t(found_.size())},
            flatMutable(voidfraction.primitiveFieldRef()), flatMutable(particleVoidfraction)
        );
    });
    voidfraction.correctBoundaryConditions();
    return totals;
}

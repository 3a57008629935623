/*---------------------------------------------------------------------------*\
Application
    voidageAccuracyFoam

Description
    A-priori accuracy and cost of the voidage models on an OpenFOAM mesh,
    through the bridge: the solver's own voidFractionModel classes (selected
    from a dictionary by voidFractionModel::New, exactly as cfdDemCoupling
    does, and calling the Rust library) are fed a fixed sphere packing on
    the case's polyMesh. For every configuration it reports the largest
    cell solid fraction before bounding (over all cells, and over the
    interior cells: for centre and divided summed from the models'
    definitions, unclipped), the volume conservation error, the
    RMS deviation of the solid fraction from the exact sphere-cell overlap,
    from that overlap filtered by the model's own kernel and from the
    nominal solid fraction over the interior cells, and the wall time per
    call (best of several repeats).

    Reference ("exact"): each sphere's bounding cube is sampled at the
    centres of a regular m^3 grid, m = max(ceil(d/min(d/N_d, h/N_h)), N_d)
    (N_d = referencePointsPerDiameter, N_h = referencePointsPerCell, h the
    smallest cell size V^(1/3) or referenceCellSize); the points inside the
    sphere are located in the mesh (candidate cells from the cell octree,
    face-plane test) and counted per cell, and each sphere's counts are
    scaled so that it deposits exactly its volume. Points outside the mesh
    (a sphere cut by a wall) are dropped before that scaling, so the
    reference conserves the particle volume as the models do. The same
    definition as accuracy/src/reference.rs, which wraps such spheres
    around the periodic cube instead: the two differ only in cells within
    d of a wall, which are not interior.

    "Filtered exact" is the reference passed through the model's own
    smoothExchange hook (for diffusion: the last step's Gamma, tau and
    operator; for diffusion configurations smoothExchange is switched on
    for this, it does not change the voidage). The other models leave it
    as it is.

    Interior cells: every vertex at least max(d_max, V^(1/3)) from the
    boundary (the non-coupled patches of all ranks); on a box that is the
    Rust tool's test, on a pipe it measures to the curved wall and the ends.

    Runs in parallel (-parallel after decomposePar): every rank reads the
    packing, the sums are reduced, and a particle on a processor face is
    hosted by the highest rank (as in the coupling).

Usage
    voidageAccuracyFoam [-dict system/voidageAccuracyDict] [-parallel]

    system/voidageAccuracyDict:
    \verbatim
    packingFile   "packing.dat";  // relative to the case; required
    repeats       5;              // timed calls per configuration, best taken; [1, 1000]
    referencePointsPerDiameter 16;// N_d, [4, 256]
    referencePointsPerCell     8; // N_h, [1, 256]
    referenceCellSize  1e-3;      // h of the rule above; default: smallest V^(1/3)
    nominalSolidFraction 0.3;     // default: particle volume / mesh volume
    output        "postProcessing/voidageAccuracy";  // results.csv, results.md
    writeFields   no;             // yes: write exactSolidFraction and, per configuration,
                                  // solidFraction_<name> (bounded) and exactFiltered_<name>
    configurations                // one entry per model setting, as in couplingProperties
    {
        centre    { voidFractionModel centre;    centreProps    { alphaMin 0.01; } }
        diffusion { voidFractionModel diffusion; diffusionProps { alphaMin 0.01; } }
    }
    \endverbatim

    Packing file: one particle per line, "x y z radius" in m; lines starting
    with # and blank lines are skipped (cargo run -p accuracy --
    --write-packing DIR writes this format).

\*---------------------------------------------------------------------------*/

#include "fvCFD.H"
#include "meshSearch.H"
#include "treeBoundBox.H"
#include "indexedOctree.H"
#include "treeDataCell.H"
#include "triSurface.H"
#include "triSurfaceSearch.H"
#include "OFstream.H"
#include "IFstream.H"
#include "OSspecific.H"
#include "zeroGradientFvPatchFields.H"
#include "voidFractionModel.H"
#include "modelSelection.H"
#include "divided.H"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace
{
using namespace Foam;

//- The particles as the models take them (flat x y z, radii)
struct packing
{
    std::vector<double> positions;
    std::vector<double> radii;
    label size() const { return label(radii.size()); }
    point x(label i) const { return point(positions[3*i], positions[3*i + 1], positions[3*i + 2]); }
};


packing readPacking(const fileName& path, const dictionary& dict)
{
    std::ifstream is(path);
    if (!is.good())
    {
        FatalIOErrorInFunction(dict)
            << "Cannot read the packing file " << path << " (keyword packingFile in "
            << dict.name() << ")" << exit(FatalIOError);
    }
    packing p;
    std::string line;
    label lineNo = 0;
    while (std::getline(is, line))
    {
        ++lineNo;
        const auto first = line.find_first_not_of(" \t\r");
        if (first == std::string::npos || line[first] == '#') continue;
        std::istringstream ls(line);
        double x, y, z, r;
        std::string rest;
        // Each value tested on its own: inf - inf would raise the floating-point trap.
        if
        (
            !(ls >> x >> y >> z >> r) || (ls >> rest)
         || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z) || !std::isfinite(r)
         || r <= 0
        )
        {
            FatalIOErrorInFunction(dict)
                << "Packing file " << path << " line " << lineNo << ": expected 'x y z radius' "
                << "(four finite numbers, radius > 0), got '" << line.c_str() << "'"
                << exit(FatalIOError);
        }
        p.positions.insert(p.positions.end(), {x, y, z});
        p.radii.push_back(r);
    }
    if (p.radii.empty())
    {
        FatalIOErrorInFunction(dict)
            << "Packing file " << path << " holds no particle" << exit(FatalIOError);
    }
    return p;
}


template<class T>
T readInRange(const dictionary& dict, const word& key, T deflt, T lo, T hi)
{
    const T v = dict.getOrDefault<T>(key, deflt);
    if (!(v >= lo && v <= hi))
    {
        FatalIOErrorInFunction(dict)
            << "Keyword " << key << " in " << dict.name() << " is " << v
            << ", valid range [" << lo << ", " << hi << "]" << exit(FatalIOError);
    }
    return v;
}


//- Neumaier-compensated sum of this rank's values, then summed over the ranks as (sum,
//  compensation) pairs: the conservation check must not measure its own round-off.
class exactSum
{
    scalar sum_ = 0, c_ = 0;
public:
    void add(scalar v)
    {
        const scalar t = sum_ + v;
        c_ += mag(sum_) >= mag(v) ? (sum_ - t) + v : (v - t) + sum_;
        sum_ = t;
    }
    scalar global() const
    {
        List<scalar> parts(Pstream::nProcs(), Zero);
        parts[Pstream::myProcNo()] = sum_;
        List<scalar> comps(Pstream::nProcs(), Zero);
        comps[Pstream::myProcNo()] = c_;
        Pstream::listCombineGather(parts, plusEqOp<scalar>());
        Pstream::listCombineScatter(parts);
        Pstream::listCombineGather(comps, plusEqOp<scalar>());
        Pstream::listCombineScatter(comps);
        exactSum all;
        forAll(parts, k)
        {
            all.add(parts[k]);
            all.add(comps[k]);
        }
        return all.sum_ + all.c_;
    }
};


//- Host cell of every particle on this rank (-1: elsewhere); a particle on a processor face
//  goes to the highest rank, as in cfdDemCoupling::locate. hosted: in the mesh of some rank.
labelList hostCells(const fvMesh& mesh, const packing& particles, boolList& hosted)
{
    meshSearch search(mesh, polyMesh::FACE_PLANES);
    boundBox local(mesh.points(), false);
    local.inflate(1e-6);
    labelList cells(particles.size(), -1);
    forAll(cells, i)
    {
        const point x = particles.x(i);
        if (local.contains(x)) cells[i] = search.findCell(x, -1, true);
    }
    labelList owner(cells.size(), -1);
    forAll(owner, i)
    {
        if (cells[i] >= 0) owner[i] = Pstream::myProcNo();
    }
    Pstream::listCombineGather(owner, maxEqOp<label>());
    Pstream::listCombineScatter(owner);
    hosted.setSize(cells.size());
    forAll(owner, i)
    {
        if (owner[i] != Pstream::myProcNo()) cells[i] = -1;
        hosted[i] = owner[i] >= 0;
    }
    return cells;
}


//- The exact overlap by quadrature (see the header): solid fraction per cell of this rank.
scalarField referenceSolidFraction
(
    const fvMesh& mesh,
    const packing& particles,
    const boolList& hosted,
    const label pointsPerDiameter,
    const label pointsPerCell,
    const scalar h,
    scalar& nPoints  // a count, as a double: it may pass 2^31
)
{
    const indexedOctree<treeDataCell>& tree = mesh.cellTree();
    const labelListList& cellCells = mesh.cellCells();
    const label n = particles.size();

    // Per sphere: the (cell, count) pairs on this rank; the counts of all ranks are summed
    // before scaling, so a sphere split by a processor boundary deposits its volume once.
    labelList start(n + 1, 0);
    DynamicList<label> hitCells;
    DynamicList<label> hitCounts;
    labelList total(n, 0);
    nPoints = 0;

    for (label i = 0; i < n; ++i)
    {
        start[i] = hitCells.size();
        const point x = particles.x(i);
        const scalar r = particles.radii[i];
        const scalar d = 2*r;
        // A particle outside the mesh is not in the models' fields either.
        if (!hosted[i]) continue;
        const labelList candidates(tree.findBox(treeBoundBox(x - vector::uniform(r), x + vector::uniform(r))));
        if (candidates.empty()) continue;
        // The sampling of accuracy/src/reference.rs, operation by operation, so that both give
        // the same points.
        const label m = max(label(std::ceil(d/min(d/pointsPerDiameter, h/pointsPerCell))), pointsPerDiameter);
        const scalar s = d/m;
        label last = candidates[0];
        for (label c = 0; c < m; ++c)
        {
            const scalar pz = x.z() - r + (c + 0.5)*s;
            const scalar dz = pz - x.z();
            for (label b = 0; b < m; ++b)
            {
                const scalar py = x.y() - r + (b + 0.5)*s;
                const scalar dy = py - x.y();
                const scalar rem = r*r - dz*dz - dy*dy;
                if (rem <= 0) continue;
                const scalar half = std::sqrt(rem);
                const label a0 = label(max(std::ceil((x.x() - half - (x.x() - r))/s - 0.5), 0.0));
                const label a1 = min(label(std::floor((x.x() + half - (x.x() - r))/s - 0.5)), m - 1);
                for (label a = a0; a <= a1; ++a)
                {
                    const point p(x.x() - r + (a + 0.5)*s, py, pz);
                    // Most points are in the last point's cell or a face neighbour of it.
                    label found = -1;
                    if (mesh.pointInCell(p, last))
                    {
                        found = last;
                    }
                    else
                    {
                        for (const label nb : cellCells[last])
                        {
                            if (mesh.pointInCell(p, nb)) { found = nb; break; }
                        }
                        if (found < 0)
                        {
                            for (const label cand : candidates)
                            {
                                if (mesh.pointInCell(p, cand)) { found = cand; break; }
                            }
                        }
                    }
                    if (found < 0) continue;  // outside this rank's cells
                    last = found;
                    ++total[i];
                    ++nPoints;
                    if (hitCells.size() > start[i] && hitCells.last() == found)
                    {
                        ++hitCounts.last();
                    }
                    else
                    {
                        hitCells.append(found);
                        hitCounts.append(1);
                    }
                }
            }
        }
    }
    start[n] = hitCells.size();
    Pstream::listCombineGather(total, plusEqOp<label>());
    Pstream::listCombineScatter(total);
    reduce(nPoints, sumOp<scalar>());

    scalarField solid(mesh.nCells(), Zero);
    for (label i = 0; i < n; ++i)
    {
        if (total[i] == 0) continue;
        const scalar d = 2*particles.radii[i];
        const scalar share = constant::mathematical::pi/6.0*d*d*d/total[i];
        for (label k = start[i]; k < start[i + 1]; ++k)
        {
            solid[hitCells[k]] += hitCounts[k]*share;
        }
    }
    solid /= mesh.V().field();
    return solid;
}


//- The boundary faces of all ranks that are not coupled (walls, inlets, outlets; not processor or
//  cyclic faces), as triangles fanned about the face centres, on every rank: a cell near a
//  processor boundary may be near another rank's wall.
triSurface boundarySurface(const fvMesh& mesh)
{
    DynamicList<point> points;
    DynamicList<labelledTri> triangles;
    for (const polyPatch& pp : mesh.boundaryMesh())
    {
        if (pp.coupled()) continue;
        forAll(pp, k)
        {
            const face& f = pp[k];
            const label centre = points.size();
            points.append(pp.faceCentres()[k]);
            for (const label pointi : f) points.append(mesh.points()[pointi]);
            forAll(f, e)
            {
                triangles.append(labelledTri(centre, centre + 1 + e, centre + 1 + f.fcIndex(e), 0));
            }
        }
    }
    List<pointField> allPoints(Pstream::nProcs());
    List<List<labelledTri>> allTriangles(Pstream::nProcs());
    allPoints[Pstream::myProcNo()] = points;
    allTriangles[Pstream::myProcNo()] = triangles;
    Pstream::gatherList(allPoints);
    Pstream::scatterList(allPoints);
    Pstream::gatherList(allTriangles);
    Pstream::scatterList(allTriangles);
    DynamicList<point> globalPoints;
    DynamicList<labelledTri> globalTriangles;
    forAll(allPoints, proci)
    {
        const label offset = globalPoints.size();
        globalPoints.append(allPoints[proci]);
        for (const labelledTri& t : allTriangles[proci])
        {
            globalTriangles.append(labelledTri(t[0] + offset, t[1] + offset, t[2] + offset, 0));
        }
    }
    return triSurface(List<labelledTri>(std::move(globalTriangles)), pointField(std::move(globalPoints)));
}


//- Cells whose vertices are all at least max(dMax, V^(1/3)) from the (non-coupled) boundary,
//  with a round-off allowance of 1e-9 V^(1/3) (also in accuracy/src/mesh.rs). On a box this is
//  the Rust tool's test (the cell's bounding box that far from the walls); on a pipe it measures
//  to the curved wall and the ends.
labelList interiorCells(const fvMesh& mesh, const scalar dMax)
{
    const triSurface boundary(boundarySurface(mesh));
    const triSurfaceSearch search(boundary);
    const scalarField size(cbrt(mesh.V().field()));
    const scalar reach = max(dMax, gMax(size));
    // Distance of every mesh point to the boundary, up to reach (beyond: reach, enough to decide).
    scalarField distance(mesh.nPoints(), reach);
    forAll(distance, pointi)
    {
        const pointIndexHit hit = search.tree().findNearest(mesh.points()[pointi], sqr(reach));
        if (hit.hit()) distance[pointi] = mag(hit.hitPoint() - mesh.points()[pointi]);
    }
    DynamicList<label> cells;
    forAll(mesh.cells(), celli)
    {
        const scalar margin = max(dMax, size[celli]) - 1e-9*size[celli];
        bool inside = true;
        for (const label pointi : mesh.cellPoints()[celli])
        {
            inside = inside && distance[pointi] >= margin;
        }
        if (inside) cells.append(celli);
    }
    return labelList(std::move(cells));
}


//- Root mean square over the given cells of all ranks
template<class F>
scalar rmsOver(const labelList& cells, F f)
{
    scalar sum = 0;
    for (const label c : cells) sum += sqr(f(c));
    label count = cells.size();
    reduce(sum, sumOp<scalar>());
    reduce(count, sumOp<label>());
    // -1: no interior cell (a NaN would trip the floating-point trap in later comparisons).
    return count > 0 ? std::sqrt(sum/count) : -1;
}


//- A cell field for -writeFields (in the start time folder)
volScalarField solidField(const fvMesh& mesh, const word& name, const scalarField& values)
{
    volScalarField f
    (
        IOobject(name, mesh.time().timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE, false),
        mesh,
        dimensionedScalar("zero", dimless, Zero),
        zeroGradientFvPatchScalarField::typeName
    );
    f.primitiveFieldRef() = values;
    f.correctBoundaryConditions();
    return f;
}


//- Largest solid fraction over the interior cells of all ranks before bounding. The peak over
//  all cells can come from a particle cut by a wall alone (the shares outside the mesh go to its
//  host cell); this is what a particle inside the mesh gets. For centre and divided it is summed
//  here from the models' definitions, independent of the model code and not clipped: V_p in the
//  host cell; V_p/29 in the cell of each satellite point x_p + r_p o_k (the offsets o_k from the
//  Rust library, the definition divided uses). A point in another rank's cells is counted by that
//  rank; one outside the mesh is dropped, since the model gives its share to the host cell, and
//  a cell holding a centre within d/2 of the boundary has a vertex that close, so it is never
//  interior. For any other model the bounded field is read: -2 when it reached 1 - alphaMin
//  (clipped, the value unknown). As accuracy/src/main.rs (interior_peak) does on its box.
scalar interiorPeak
(
    const fvMesh& mesh,
    const word& model,
    const packing& particles,
    const labelList& hostCells,
    const labelList& interior,
    const scalarField& solid,
    const scalar alphaMin
)
{
    // -1: no interior cell (no value; a NaN would trip the floating-point trap).
    if (returnReduce(interior.size(), sumOp<label>()) == 0) return -1;
    scalar peak = 0;
    if (model == "centre" || model == "divided")
    {
        const List<vector> offsets
        (
            model == "divided" ? voidFractionModels::divided::satelliteOffsets() : List<vector>(1, Zero)
        );
        meshSearch search(mesh, polyMesh::FACE_PLANES);
        boundBox local(mesh.points(), false);
        local.inflate(1e-6);
        scalarField deposit(mesh.nCells(), Zero);
        forAll(hostCells, i)
        {
            const scalar d = 2*particles.radii[i];
            const scalar share = constant::mathematical::pi/6.0*d*d*d/offsets.size();
            if (model == "centre")
            {
                if (hostCells[i] >= 0) deposit[hostCells[i]] += share;
                continue;
            }
            for (const vector& o : offsets)
            {
                const point p = particles.x(i) + particles.radii[i]*o;
                const label c = local.contains(p) ? search.findCell(p, -1, true) : -1;
                if (c >= 0) deposit[c] += share;
            }
        }
        for (const label c : interior) peak = max(peak, deposit[c]/mesh.V()[c]);
        return returnReduce(peak, maxOp<scalar>());
    }
    for (const label c : interior) peak = max(peak, solid[c]);
    reduce(peak, maxOp<scalar>());
    // Bounding writes alpha_f = alphaMin exactly: a clipped cell reads 1 - alphaMin up to the
    // round-off of 1 - (1 - x).
    return peak >= 1 - alphaMin - 1e-12 ? -2 : peak;
}


struct result
{
    word name;
    word model;
    scalar maxSolid = 0;
    scalar maxSolidInterior = 0;
    scalar alphaMin = 0;
    scalar conservation = 0;
    scalar rmsExact = 0;
    scalar rmsFiltered = 0;
    scalar rmsNominal = 0;
    label clippedCells = 0;
    scalar bestSeconds = 0;
    scalar firstSeconds = 0;
};


std::string fmt(scalar x)
{
    if (x < 0) return "-";
    if (x == 0) return "0";
    char buf[32];
    std::snprintf(buf, sizeof buf, (mag(x) < 1e-3 || mag(x) >= 1e4) ? "%.1e" : "%.3f", x);
    return buf;
}


//- A solid-fraction peak for the tables: "> 1 - alphaMin" (Markdown) or "clipped" (CSV) for a
//  clipped one (-2), as the Rust tool writes it
std::string peakText(const scalar peak, const scalar alphaMin, const bool markdown)
{
    if (peak == -2) return markdown ? "> " + fmt(1 - alphaMin) : "clipped";
    if (markdown) return fmt(peak);
    if (peak == -1) return "";
    std::ostringstream os;
    os.precision(17);
    os << peak;
    return os.str();
}

} // End anonymous namespace


int main(int argc, char *argv[])
{
    argList::addNote
    (
        "A-priori accuracy and cost of the voidage models (the solver's own classes, through"
        " the Rust bridge) for a sphere packing on this mesh; see docs/voidage-accuracy-openfoam.md"
    );
    argList::addOption("dict", "file", "the settings (default: system/voidageAccuracyDict)");

    #include "setRootCase.H"
    #include "createTime.H"
    #include "createMesh.H"

    const fileName dictPath(args.getOrDefault<fileName>("dict", "system/voidageAccuracyDict"));
    const IOdictionary settings
    (
        IOobject
        (
            dictPath.name(),
            dictPath.path() == "." ? fileName(runTime.system()) : dictPath.path(),
            mesh,
            IOobject::MUST_READ,
            IOobject::NO_WRITE
        )
    );
    checkKeywords
    (
        settings,
        {
            "packingFile", "repeats", "referencePointsPerDiameter", "referencePointsPerCell",
            "referenceCellSize", "nominalSolidFraction", "output", "writeFields", "configurations"
        }
    );
    fileName packingPath(settings.get<fileName>("packingFile"));
    packingPath.expand();
    if (!packingPath.isAbsolute()) packingPath = runTime.globalPath()/packingPath;
    const label repeats = readInRange<label>(settings, "repeats", 5, 1, 1000);
    const label perDiameter = readInRange<label>(settings, "referencePointsPerDiameter", 16, 4, 256);
    const label perCell = readInRange<label>(settings, "referencePointsPerCell", 8, 1, 256);
    const scalarField cellSize(cbrt(mesh.V().field()));
    const scalar h = readInRange<scalar>(settings, "referenceCellSize", gMin(cellSize), VSMALL, GREAT);
    const bool writeFields = settings.getOrDefault<bool>("writeFields", false);
    const dictionary& configurations = settings.subDict("configurations");
    if (configurations.empty())
    {
        FatalIOErrorInFunction(configurations)
            << "No configuration in " << configurations.name() << exit(FatalIOError);
    }
    for (const entry& e : configurations)
    {
        if (!e.isDict())
        {
            FatalIOErrorInFunction(configurations)
                << "Entry '" << e.keyword() << "' in " << configurations.name()
                << " is not a dictionary { voidFractionModel ...; <model>Props { ... } }"
                << exit(FatalIOError);
        }
    }

    // Particles, host cells, particle volume.
    const packing particles(readPacking(packingPath, settings));
    const label n = particles.size();
    boolList hosted;
    const labelList cells(hostCells(mesh, particles, hosted));
    std::vector<int32_t> cells32(cells.begin(), cells.end());
    const std::vector<double> velocities(3*n, 0.0);
    particleSlots slots;
    slots.n = n;
    slots.positions = particles.positions.data();
    slots.velocities = velocities.data();
    slots.radii = particles.radii.data();
    slots.cells = cells32.data();

    exactSum hostedSum, allVolume;
    label nHosted = 0;
    scalar dMax = 0;
    for (label i = 0; i < n; ++i)
    {
        const scalar d = 2*particles.radii[i];
        const scalar vp = constant::mathematical::pi/6.0*d*d*d;
        allVolume.add(Pstream::master() ? vp : 0);
        dMax = max(dMax, d);
        if (cells[i] >= 0)
        {
            hostedSum.add(vp);
            ++nHosted;
        }
    }
    reduce(nHosted, sumOp<label>());
    const scalar hostedVolume = hostedSum.global();
    const scalar meshVolume = gSum(mesh.V().field());
    const scalar nominal = settings.found("nominalSolidFraction")
        ? readInRange<scalar>(settings, "nominalSolidFraction", 0, 0, 1)
        : allVolume.global()/meshVolume;
    const label nCells = returnReduce(mesh.nCells(), sumOp<label>());
    Info<< "Packing " << packingPath << ": " << n << " particles, d up to " << dMax << " m, "
        << n - nHosted << " outside the mesh" << nl
        << "Mesh: " << nCells << " cells, V^(1/3) " << gMin(cellSize) << " ... " << gMax(cellSize)
        << " m; nominal solid fraction " << nominal << endl;
    if (nHosted == 0)
    {
        FatalIOErrorInFunction(settings)
            << "No particle of " << packingPath << " lies in the mesh" << exit(FatalIOError);
    }

    // Built on every rank before anything that may use them: their construction is collective.
    (void)mesh.tetBasePtIs();
    (void)mesh.cellTree();

    const auto refStart = std::chrono::steady_clock::now();
    scalar nPoints = 0;
    const scalarField exact(referenceSolidFraction(mesh, particles, hosted, perDiameter, perCell, h, nPoints));
    const scalar refSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - refStart).count();
    const labelList interior(interiorCells(mesh, dMax));
    const label nInterior = returnReduce(interior.size(), sumOp<label>());
    if (writeFields)
    {
        solidField(mesh, "exactSolidFraction", exact).write();
    }
    const scalar rmsExactNominal = rmsOver(interior, [&](label c) { return exact[c] - nominal; });
    Info<< "Reference: " << nPoints << " quadrature points (h " << h << " m), "
        << refSeconds << " s; " << nInterior << " interior cells (at least max(d, h) from the walls)"
        << "; RMS(exact - nominal) " << rmsExactNominal << nl << endl;

    List<result> results;
    for (const entry& e : configurations)
    {
        // The filtered reference goes through the model's smoothExchange: switch it on for
        // diffusion (it changes the exchange fields only, never the voidage).
        dictionary cfg(e.dict());
        const word model(cfg.get<word>("voidFractionModel"));
        if (model == "diffusion" && cfg.found("diffusionProps"))
        {
            cfg.subDict("diffusionProps").set("smoothExchange", true);
        }
        Info<< "Configuration " << e.keyword() << ": ";
        autoPtr<voidFractionModel> vfm(voidFractionModel::New(cfg, mesh));

        volScalarField voidfraction
        (
            IOobject("voidfraction", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE, false),
            mesh,
            dimensionedScalar("one", dimless, 1),
            zeroGradientFvPatchScalarField::typeName
        );
        scalarField particleVoidfraction(n, 1);

        result res;
        res.name = e.keyword();
        res.model = model;
        voidageTotals totals{};
        res.bestSeconds = GREAT;
        // One untimed call for the first-call cost (octree, allocation), then the repeats.
        for (label k = 0; k <= repeats; ++k)
        {
            const auto t0 = std::chrono::steady_clock::now();
            totals = vfm->compute(slots, voidfraction, particleVoidfraction);
            scalar dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            reduce(dt, maxOp<scalar>());
            if (k == 0) res.firstSeconds = dt;
            else res.bestSeconds = min(res.bestSeconds, dt);
        }
        res.maxSolid = returnReduce(totals.max_solid_fraction, maxOp<scalar>());
        res.clippedCells = returnReduce(label(totals.clipped_cells), sumOp<label>());
        const scalar clipped = returnReduce(totals.clipped_volume, sumOp<scalar>());

        const scalarField solid(1 - voidfraction.primitiveField());
        // Every model's Props holds alphaMin (required by each).
        res.alphaMin = cfg.subDict(word(model + "Props")).get<scalar>("alphaMin");
        res.maxSolidInterior = interiorPeak(mesh, model, particles, cells, interior, solid, res.alphaMin);
        exactSum inCells;
        forAll(solid, c) inCells.add(solid[c]*mesh.V()[c]);
        res.conservation = mag(inCells.global() + clipped - hostedVolume)/hostedVolume;

        volScalarField filtered
        (
            IOobject("exactFiltered", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE, false),
            mesh,
            dimensionedScalar("zero", dimless, Zero),
            zeroGradientFvPatchScalarField::typeName
        );
        filtered.primitiveFieldRef() = exact;
        volVectorField zeroVelocity
        (
            IOobject("zeroUs", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE, false),
            mesh,
            dimensionedVector("zero", dimVelocity, Zero),
            zeroGradientFvPatchVectorField::typeName
        );
        vfm->smoothExchange(filtered, zeroVelocity);

        res.rmsExact = rmsOver(interior, [&](label c) { return solid[c] - exact[c]; });
        res.rmsFiltered = rmsOver(interior, [&](label c) { return solid[c] - filtered[c]; });
        res.rmsNominal = rmsOver(interior, [&](label c) { return solid[c] - nominal; });
        if (writeFields)
        {
            solidField(mesh, "solidFraction_" + res.name, solid).write();
            solidField(mesh, "exactFiltered_" + res.name, filtered.primitiveField()).write();
        }
        Info<< "  max alpha_p " << res.maxSolid << " (interior "
            << peakText(res.maxSolidInterior, res.alphaMin, true).c_str() << "), conservation " << res.conservation
            << ", " << res.bestSeconds*1e6 << " us per call" << endl;
        results.append(res);
    }

    // Report: CSV and Markdown (also on stdout).
    std::ostringstream csv, md;
    csv << "configuration,model,cells,particles,outside,nominal,interior_cells,max_solid,"
           "conservation,rms_exact,rms_filtered,rms_nominal,rms_exact_nominal,clipped_cells,"
           "time_us,first_call_us,ns_per_particle,ns_per_cell,max_solid_interior\n";
    md << "| configuration | model | cells | particles | max alpha_p | max alpha_p interior"
          " | conservation | RMS vs exact | RMS vs filtered exact | RMS vs nominal | wall us/call | first call us |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    csv.precision(17);
    for (const result& r : results)
    {
        csv << r.name << ',' << r.model << ',' << nCells << ',' << nHosted << ',' << n - nHosted
            << ',' << nominal << ',' << nInterior << ',' << r.maxSolid << ',' << r.conservation
            << ',' << r.rmsExact << ',' << r.rmsFiltered << ',' << r.rmsNominal << ','
            << rmsExactNominal << ',' << r.clippedCells << ',' << r.bestSeconds*1e6 << ','
            << r.firstSeconds*1e6 << ',' << r.bestSeconds*1e9/nHosted << ','
            << r.bestSeconds*1e9/nCells << ','
            << peakText(r.maxSolidInterior, r.alphaMin, false) << '\n';
        char times[64];
        std::snprintf(times, sizeof times, "%.0f | %.0f", r.bestSeconds*1e6, r.firstSeconds*1e6);
        md << "| " << r.name << " | " << r.model << " | " << nCells << " | " << nHosted << " | "
           << fmt(r.maxSolid) << " | " << peakText(r.maxSolidInterior, r.alphaMin, true) << " | "
           << fmt(r.conservation) << " | " << fmt(r.rmsExact) << " | "
           << fmt(r.rmsFiltered) << " | " << fmt(r.rmsNominal) << " | " << times << " |\n";
    }
    Info<< nl << md.str().c_str() << endl;

    fileName outDir(settings.getOrDefault<fileName>("output", "postProcessing/voidageAccuracy"));
    outDir.expand();
    if (!outDir.isAbsolute()) outDir = runTime.globalPath()/outDir;
    if (Pstream::master())
    {
        mkDir(outDir);
        OFstream(outDir/"results.csv")() << csv.str().c_str();
        OFstream(outDir/"results.md")() << md.str().c_str();
    }
    Info<< "Wrote " << outDir/"results.csv" << " and results.md" << nl << "End" << nl << endl;
    return 0;
}

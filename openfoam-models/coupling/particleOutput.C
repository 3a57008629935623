#include "particleOutput.H"
#include "OFstream.H"
#include "OSspecific.H"
#include "Pstream.H"
#include "ops.H"
#include <algorithm>
#include <cmath>
#include <vector>

namespace
{
    using namespace Foam;

    // Values per slot gathered from the ranks: force (3), fluid velocity (3), fluid fraction,
    // holding rank + 1 (0 where no rank holds it).
    constexpr label width = 8;

    template<class Value>
    void dataArray
    (
        OFstream& os,
        const char* type,
        const char* name,
        label components,
        const std::vector<label>& present,
        Value value
    )
    {
        os  << "        <DataArray type=\"" << type << "\" Name=\"" << name
            << "\" NumberOfComponents=\"" << components << "\" format=\"ascii\">\n";
        for (const label i : present)
        {
            for (label c = 0; c < components; ++c)
            {
                os  << ' ' << value(i, c);
            }
            os  << '\n';
        }
        os  << "        </DataArray>\n";
    }
}


Foam::particleOutput::particleOutput(const fvMesh& mesh)
:
    mesh_(mesh),
    dir_(mesh.time().globalPath()/"postProcessing"/"cfdDemCoupling"/"particles")
{}


bool Foam::particleOutput::written() const
{
    // The master's answer for all, so that every rank takes the same (collective) branch.
    const bool found =
        Pstream::master() && isFile(dir_/("particles_" + mesh_.time().timeName() + ".vtp"));
    return returnReduce(found, orOp<bool>());
}


void Foam::particleOutput::write
(
    const particleSlots& slots,
    const double* fluidForce,
    const double* fluidVelocity,
    const scalarField& fluidFraction
) const
{
    // Positions, velocities and radii are global (LIGGGHTS sums them over the ranks); what the
    // coupling computed lives on the rank holding the particle.
    scalarList held(width*slots.n, scalar(0));
    for (label i = 0; i < slots.n; ++i)
    {
        if (slots.cells[i] < 0) continue;
        for (label c = 0; c < 3; ++c)
        {
            held[width*i + c] = fluidForce[3*i + c];
            held[width*i + 3 + c] = fluidVelocity[3*i + c];
        }
        held[width*i + 6] = fluidFraction[i];
        held[width*i + 7] = Pstream::myProcNo() + 1;
    }
    Pstream::listCombineGather(held, plusEqOp<scalar>());
    if (!Pstream::master()) return;

    std::vector<label> present;
    std::vector<double> diameters;
    for (label i = 0; i < slots.n; ++i)
    {
        if (slots.radii[i] > 0)
        {
            present.push_back(i);
            diameters.push_back(2*slots.radii[i]);
        }
    }
    // Size classes: distinct diameters (to 1e-6 relative), numbered from the smallest.
    std::sort(diameters.begin(), diameters.end());
    std::vector<double> classes;
    for (const double d : diameters)
    {
        if (classes.empty() || d > classes.back()*(1 + 1e-6)) classes.push_back(d);
    }
    const auto sizeClass = [&](label i)
    {
        const double d = 2*slots.radii[i];
        return label(std::lower_bound(classes.begin(), classes.end(), d*(1 - 1e-6)) - classes.begin());
    };

    mkDir(dir_);
    OFstream os(dir_/("particles_" + mesh_.time().timeName() + ".vtp"));
    os.precision(15);
    const label n = label(present.size());
    os  << "<?xml version=\"1.0\"?>\n"
        << "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
        << "  <PolyData>\n"
        << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
        << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
        << "      <PointData Scalars=\"diameter\" Vectors=\"fluidForce\">\n";
    dataArray(os, "Int32", "id", 1, present, [](label i, label) { return i + 1; });
    dataArray(os, "Float64", "diameter", 1, present, [&](label i, label) { return 2*slots.radii[i]; });
    dataArray(os, "Int32", "sizeClass", 1, present, [&](label i, label) { return sizeClass(i); });
    dataArray(os, "Float64", "velocity", 3, present,
        [&](label i, label c) { return slots.velocities[3*i + c]; });
    dataArray(os, "Float64", "fluidForce", 3, present,
        [&](label i, label c) { return held[width*i + c]; });
    dataArray(os, "Float64", "fluidVelocity", 3, present,
        [&](label i, label c) { return held[width*i + 3 + c]; });
    dataArray(os, "Float64", "fluidFraction", 1, present,
        [&](label i, label) { return held[width*i + 7] > 0 ? held[width*i + 6] : 1.0; });
    dataArray(os, "Int32", "processor", 1, present,
        [&](label i, label) { return label(std::lround(held[width*i + 7])) - 1; });
    os  << "      </PointData>\n"
        << "      <Points>\n";
    dataArray(os, "Float64", "position", 3, present,
        [&](label i, label c) { return slots.positions[3*i + c]; });
    os  << "      </Points>\n"
        << "      <Verts>\n"
        << "        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n";
    for (label k = 0; k < n; ++k) os << ' ' << k;
    os  << "\n        </DataArray>\n"
        << "        <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n";
    for (label k = 0; k < n; ++k) os << ' ' << k + 1;
    os  << "\n        </DataArray>\n"
        << "      </Verts>\n"
        << "    </Piece>\n"
        << "  </PolyData>\n"
        << "</VTKFile>\n";
    writeSeries();
}


void Foam::particleOutput::writeSeries() const
{
    // Every particles_<time>.vtp in the folder, in time order: a continued run adds to the
    // series of the run it continues.
    std::vector<std::pair<scalar, word>> files;
    for (const fileName& f : readDir(dir_, fileName::FILE))
    {
        const word stem(f.lessExt());
        if (f.ext() != "vtp" || stem.find("particles_") != 0) continue;
        scalar t = 0;
        if (readScalar(stem.substr(10), t)) files.emplace_back(t, f);
    }
    std::sort(files.begin(), files.end());
    OFstream os(dir_/"particles.pvd");
    os.precision(12);
    os  << "<?xml version=\"1.0\"?>\n"
        << "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
        << "  <Collection>\n";
    for (const auto& file : files)
    {
        os  << "    <DataSet timestep=\"" << file.first << "\" part=\"0\" file=\""
            << file.second << "\"/>\n";
    }
    os  << "  </Collection>\n"
        << "</VTKFile>\n";
}

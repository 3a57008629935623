#include "couplingDiagnostics.H"
#include "modelSelection.H"
#include "gravityMeshObject.H"
#include "Pstream.H"
#include "ops.H"
#include "logFile.H"

namespace
{
    // Values per class from the bridge: count, |f_pf|, |f_c|, buoyant weight, axial velocity,
    // front, rear, DEM-sampled |f_c|.
    constexpr int nClassValues = 8;

    rust::Box<coupling::Diagnostics> makeDiagnostics
    (
        const Foam::fvMesh& mesh,
        const Foam::dictionary& dict,
        Foam::scalar rho
    )
    {
        using namespace Foam;
        const scalarList diameters(dict.get<scalarList>("classDiameters"));
        // Each particle goes to the class of nearest diameter: a repeated diameter's second
        // class would stay empty.
        forAll(diameters, i)
        {
            for (label j = 0; j < i; ++j)
            {
                if (diameters[j] == diameters[i])
                {
                    FatalIOErrorInFunction(dict)
                        << "classDiameters " << diameters << " in " << dict.name() << " lists "
                        << diameters[i] << " twice: give each size class once (m)"
                        << exit(FatalIOError);
                }
            }
        }
        if (diameters.empty())
        {
            FatalIOErrorInFunction(dict)
                << "classDiameters in " << dict.name() << " is empty: give the diameter (m)"
                << " of each size class, e.g. (0.002 0.004)" << exit(FatalIOError);
        }
        const scalar particleDensity = dict.get<scalar>("particleDensity");
        const scalar binWidth = dict.get<scalar>("profileBinWidth");
        const scalar axisRadius = dict.get<scalar>("axisRadius");
        const vector axisPoint(dict.getOrDefault<vector>("axisPoint", Zero));
        const vector g = meshObjects::gravity::New(mesh.time()).value();
        const vector axis = -g/max(mag(g), VSMALL);
        const scalarField along(mesh.points() & axis);
        const scalar start = gMin(along);
        const scalar end = gMax(along);
        return checkedSetup(dict, [&]
        {
            return coupling::new_diagnostics
            (
                rust::Slice<const double>(diameters.cdata(), size_t(diameters.size())),
                particleDensity, rho, {g.x(), g.y(), g.z()},
                {axisPoint.x(), axisPoint.y(), axisPoint.z()}, start, end, binWidth, axisRadius
            );
        });
    }

    // The times at which axial profiles are written, increasing and not negative.
    Foam::scalarList readProfileTimes(const Foam::dictionary& dict)
    {
        using namespace Foam;
        const scalarList times(dict.getOrDefault<scalarList>("profileTimes", scalarList()));
        forAll(times, i)
        {
            const bool negative = !(times[i] >= 0);
            if (negative || (i > 0 && !(times[i] > times[i - 1])))
            {
                FatalIOErrorInFunction(dict)
                    << "profileTimes " << times << " in " << dict.name() << ": entry " << i
                    << " (" << times[i] << " s) is "
                    << (negative ? "negative" : "not after " + Foam::name(times[i - 1]) + " s").c_str()
                    << ". Valid: times >= 0 s in increasing order" << exit(FatalIOError);
            }
        }
        return times;
    }

    template<class Op>
    void combine(Foam::scalarList& values, const Op& op)
    {
        if (Foam::Pstream::parRun())
        {
            Foam::Pstream::listCombineGather(values, op);
            Foam::Pstream::listCombineScatter(values);
        }
    }

    // Combines two ranks' class sums (nClassValues per class): value 5 of a class, its
    // front, is the larger, value 6, its rear, the smaller, the others add up.
    struct classSumsOp
    {
        void operator()(Foam::scalarList& x, const Foam::scalarList& y) const
        {
            forAll(x, i)
            {
                switch (i % nClassValues)
                {
                    case 5: x[i] = Foam::max(x[i], y[i]); break;
                    case 6: x[i] = Foam::min(x[i], y[i]); break;
                    default: x[i] += y[i];
                }
            }
        }
    };
}


Foam::couplingDiagnostics::couplingDiagnostics
(
    const fvMesh& mesh,
    const dictionary& dict,
    scalar fluidDensity,
    bool demContactForce
)
:
    mesh_(mesh),
    dict_(dict),
    demContactForce_(demContactForce),
    diagnostics_(makeDiagnostics(mesh, dict, fluidDensity)),
    profileTimes_(readProfileTimes(dict)),
    classSums_(nClassValues*diagnostics_->n_classes(), Zero),
    profileSums_(diagnostics_->n_bins()*(4 + diagnostics_->n_classes()), Zero),
    startTimeName_(mesh.time().timeName())
{
    // Profiles already behind the start time (a restarted run) were written before.
    while (nextProfile_ < profileTimes_.size() && profileTimes_[nextProfile_] < mesh.time().value())
    {
        ++nextProfile_;
    }
}


void Foam::couplingDiagnostics::check
(
    const fvMesh& mesh,
    const dictionary& dict,
    scalar fluidDensity
)
{
    checkKeywords(dict, keywords());
    (void)makeDiagnostics(mesh, dict, fluidDensity);
    (void)readProfileTimes(dict);
}


void Foam::couplingDiagnostics::openLog()
{
    csv_ = newLogFile(mesh_.time(), startTimeName_, "diagnostics");
    OFstream& os = csv_();
    os  << "time";
    const label n = label(diagnostics_->n_classes());
    for (label k = 0; k <= n; ++k)
    {
        const word tag(k < n ? Foam::name(k) : word("all"));
        for (const char* column : {"n", "sigmaPf", "sigmaCol", "wAxial", "front", "rear"})
        {
            os  << ',' << column << '_' << tag;
        }
        if (demContactForce_)
        {
            os  << ",sigmaColDem_" << tag;
        }
    }
    os  << nl;
}


void Foam::couplingDiagnostics::update
(
    const particleSlots& slots,
    rust::Slice<const double> fluidForce,
    rust::Slice<const double> demContactForce,
    const volScalarField& voidfraction,
    bool log
)
{
    // The contact force of sigmaCol, m dv/dt - m g - F_fluid,old, takes the fluid force of the
    // last step, which only the particle's host rank computed: a particle that crossed to this
    // rank lost it, and sigmaCol on 3 ranks was 25 % off serial where particles crossed. So every
    // rank keeps every particle's: each rank adds those of the particles it hosts (the buffer
    // may hold other values for the rest, e.g. the forces of a restart on every rank), so the
    // sum over the ranks is each host's force exactly.
    rust::Slice<const double> force = fluidForce;
    if (Pstream::parRun())
    {
        allFluidForce_.setSize(label(fluidForce.size()));
        for (label i = 0; i < slots.n; ++i)
        {
            for (label k = 0; k < 3; ++k)
            {
                allFluidForce_[3*i + k] = slots.cells[i] >= 0 ? fluidForce[3*i + k] : 0;
            }
        }
        combine(allFluidForce_, plusEqOp<scalar>());
        force = rust::Slice<const double>(allFluidForce_.cdata(), size_t(allFluidForce_.size()));
    }
    checkedStep("diagnostics", [&]
    {
        diagnostics_->accumulate_classes
        (
            slots.positionSlice(), slots.velocitySlice(), slots.radiusSlice(), slots.cellSlice(),
            force, demContactForce, mesh_.time().deltaTValue(), flatMutable(classSums_)
        );
    });

    // Sums over the ranks, in one reduction: front is a maximum, rear a minimum, the rest
    // add up.
    const label n = label(diagnostics_->n_classes());
    scalarList sums(classSums_);
    if (Pstream::parRun())
    {
        Pstream::combineGather(sums, classSumsOp());
        Pstream::combineScatter(sums);
    }
    const auto front = [&sums](label k) { return sums[nClassValues*k + 5]; };
    const auto rear = [&sums](label k) { return sums[nClassValues*k + 6]; };

    if (!log) return;
    if (Pstream::master() && !csv_.valid())
    {
        openLog();
    }
    if (csv_.valid())
    {
        OFstream& os = csv_();
        os  << mesh_.time().value();
        scalarList all(nClassValues, Zero);
        all[5] = -GREAT;
        all[6] = GREAT;
        // s: the nClassValues sums of a class, front and rear already combined.
        auto row = [&os, this](const scalar* s, scalar front, scalar rear)
        {
            const scalar count = s[0], weight = s[3];
            const bool any = count > 0;
            os  << ',' << count << ',' << (any ? s[1]/weight : 0) << ',' << (any ? s[2]/weight : 0)
                << ',' << (any ? s[4]/count : 0) << ',' << (any ? front : 0) << ','
                << (any ? rear : 0);
            if (demContactForce_)
            {
                os  << ',' << (any ? s[7]/weight : 0);
            }
        };
        for (label k = 0; k < n; ++k)
        {
            const scalar* s = &sums[nClassValues*k];
            row(s, front(k), rear(k));
            for (int j : {0, 1, 2, 3, 4, 7}) all[j] += s[j];
            if (s[0] > 0)
            {
                all[5] = max(all[5], front(k));
                all[6] = min(all[6], rear(k));
            }
        }
        row(all.cdata(), all[5], all[6]);
        os  << nl;
        os.flush();
    }

    const scalar t = mesh_.time().value();
    if (nextProfile_ < profileTimes_.size() && t >= profileTimes_[nextProfile_] - 0.5*mesh_.time().deltaTValue())
    {
        writeProfile(slots, voidfraction);
        ++nextProfile_;
    }
}


void Foam::couplingDiagnostics::writeProfile
(
    const particleSlots& slots,
    const volScalarField& voidfraction
)
{
    checkedStep("axial profile", [&]
    {
        diagnostics_->accumulate_profile
        (
            flat(mesh_.C().primitiveField()), flat(mesh_.V().field()),
            flat(voidfraction.primitiveField()), slots.positionSlice(), slots.radiusSlice(),
            slots.cellSlice(), flatMutable(profileSums_)
        );
    });
    scalarList sums(profileSums_);
    combine(sums, plusEqOp<scalar>());
    if (!Pstream::master()) return;

    const label n = label(diagnostics_->n_classes());
    const label columns = 4 + n;
    const fileName dir(mesh_.time().globalPath()/"postProcessing"/"cfdDemCoupling"/"profiles");
    mkDir(dir);
    const fileName file(dir/(mesh_.time().timeName() + ".csv"));
    OFstream os(file);
    os.precision(8);
    os  << "z,solidFractionAxis,solidFractionSection";
    for (label k = 0; k < n; ++k) os << ",solidFraction_" << k;
    os  << nl;
    for (label b = 0; b < label(diagnostics_->n_bins()); ++b)
    {
        const scalar* s = &sums[columns*b];
        if (s[0] <= 0) continue;
        os  << diagnostics_->bin_centre(size_t(b)) << ',' << (s[2] > 0 ? s[3]/s[2] : 0) << ','
            << s[1]/s[0];
        for (label k = 0; k < n; ++k) os << ',' << s[4 + k]/s[0];
        os  << nl;
    }
}

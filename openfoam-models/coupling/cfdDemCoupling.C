#include "cfdDemCoupling.H"
#include "modelSelection.H"
#include "fvc.H"
#include "clockTime.H"
#include "Pstream.H"
#include "ops.H"
#include "logFile.H"
#include <algorithm>
#include <fstream>
#include <sstream>

namespace
{
    using Foam::label;

    // The keywords of couplingProperties, and the Props dictionaries of the models that read
    // one (those of models not selected may stay, as users switch models by name): a misspelt
    // keyword would otherwise leave its default in force without a word.
    const Foam::dictionary& checkedCouplingKeywords(const Foam::dictionary& dict)
    {
        Foam::checkKeywords
        (
            dict,
            {
                "couplingInterval", "demScript", "voidFractionModel", "interpolationModel",
                "forceModels", "particleDrag", "voidfractionRate", "diagnostics",
                "centreProps", "dividedProps", "diffusionProps", "ErgunWenYuDragProps",
                "virtualMassProps"
            }
        );
        return dict;
    }

    Foam::label readInterval(const Foam::dictionary& dict)
    {
        const label n = dict.get<label>("couplingInterval");
        if (n < 1)
        {
            FatalIOErrorInFunction(dict)
                << "couplingInterval " << n << " in " << dict.name()
                << " must be a whole number of DEM steps >= 1" << Foam::exit(Foam::FatalIOError);
        }
        return n;
    }

    // The diagnostics' keywords, checked before LIGGGHTS starts, and how often the DEM samples
    // the contact force for sigmaColDem: every contactForceSampleInterval DEM steps (default 1;
    // 0 = not at all, demStepContactForce no). The sample is an atom-style variable per particle
    // and sampled step, a third of the DEM time of the binary pipe when taken at every step; a
    // contact lasts tens of DEM steps, so every few steps gives the same averages
    // (docs/models.md), and a run that needs only the coupling-step sigmaCol can leave it out.
    Foam::label contactForceSampleInterval
    (
        const Foam::dictionary& couplingDict,
        const Foam::label couplingInterval,
        const Foam::fvMesh& mesh,
        const Foam::scalar fluidDensity
    )
    {
        using namespace Foam;
        if (!couplingDict.found("diagnostics"))
        {
            return 0;
        }
        const dictionary& diagnostics = couplingDict.subDict("diagnostics");
        // Every value checked here, before LIGGGHTS starts and writes over the last run's output.
        couplingDiagnostics::check(mesh, diagnostics, fluidDensity);
        const bool sampled = diagnostics.getOrDefault<Switch>("demStepContactForce", true);
        const label every = diagnostics.getOrDefault<label>("contactForceSampleInterval", 1);
        // The fix averages whole windows of couplingInterval DEM steps, each closing at a
        // coupling step: the samples must fall on the same steps in every window.
        if (every < 1 || couplingInterval % every != 0)
        {
            std::string divisors;
            for (label k = 1; k <= couplingInterval; ++k)
            {
                if (couplingInterval % k == 0)
                {
                    divisors += (divisors.empty() ? "" : " ") + std::to_string(k);
                }
            }
            FatalIOErrorInFunction(diagnostics)
                << "contactForceSampleInterval " << every << " in " << diagnostics.name()
                << " must be a whole number of DEM steps that divides couplingInterval "
                << couplingInterval << ". Valid values: " << divisors.c_str()
                << exit(FatalIOError);
        }
        if (!sampled)
        {
            Info<< "Diagnostics: demStepContactForce off: no sigmaColDem columns (the DEM"
                << " does not sample the contact force at every DEM step)" << nl;
            return 0;
        }
        if (every > 1)
        {
            Info<< "Diagnostics: sigmaColDem samples the contact force every " << every
                << " DEM steps (" << couplingInterval/every << " samples a coupling step)" << nl;
        }
        return every;
    }

    Foam::fileName readScript(const Foam::dictionary& dict)
    {
        Foam::fileName script(dict.get<Foam::fileName>("demScript"));
        script.expand();
        return script;
    }

    // The DEM script, checked before LIGGGHTS starts: it must be a file, and must not advance
    // the DEM itself (the solver runs couplingInterval DEM steps per CFD step; a run command
    // in the script would start the DEM ahead of the fluid). "run 0" sets the system up
    // without a step and may stay. Included files are not read.
    Foam::fileName checkedScript(const Foam::dictionary& dict)
    {
        using namespace Foam;
        const fileName script(readScript(dict));
        if (!isFile(script))
        {
            FatalIOErrorInFunction(dict)
                << "demScript " << script << " in " << dict.name() << " (relative to "
                << cwd() << ") " << (isDir(script) ? "is a folder, not" : "is not") << " a file:"
                << " give the LIGGGHTS input script of the coupled run" << exit(FatalIOError);
        }
        std::ifstream is(script);
        std::string line;
        for (label lineNo = 1; std::getline(is, line); ++lineNo)
        {
            std::istringstream words(line.substr(0, line.find('#')));
            std::string command, steps;
            if (words >> command && command == "run" && !(words >> steps && steps == "0"))
            {
                FatalIOErrorInFunction(dict)
                    << "demScript " << script << " (in " << dict.name() << ") line " << lineNo
                    << ": '" << line.c_str() << "'. The solver advances the DEM itself,"
                    << " couplingInterval DEM steps per CFD step; remove the run command"
                    << " (settle the bed in the initialisation script instead; run 0 may stay)"
                    << exit(FatalIOError);
            }
        }
        return script;
    }

    int readRateForm(const Foam::dictionary& dict)
    {
        const Foam::word form(dict.getOrDefault<Foam::word>("voidfractionRate", "solidFlux"));
        const Foam::wordList valid{"solidFlux", "timeDerivative", "none"};
        const Foam::label index = valid.find(form);
        if (index < 0)
        {
            Foam::unknownModel(dict, "voidfractionRate", form, valid);
        }
        return int(index);
    }

    // How LIGGGHTS applies the drag between two coupling steps (docs/models.md, particleDrag):
    // explicit holds the force of the coupling instant, unstable for a CFD step above twice
    // the particle response time; the implicit forms re-evaluate a linearised force at every
    // DEM step (fix couple/cfd/force/implicit).
    Foam::cfdDemCoupling::particleDragForm readParticleDrag(const Foam::dictionary& dict)
    {
        using form = Foam::cfdDemCoupling::particleDragForm;
        const Foam::word name(dict.getOrDefault<Foam::word>("particleDrag", "implicitMixture"));
        const Foam::wordList valid{"explicit", "implicit", "implicitMixture"};
        const Foam::label index = valid.find(name);
        if (index < 0)
        {
            Foam::unknownModel(dict, "particleDrag", name, valid);
        }
        return index == 0 ? form::explicitForce : index == 1 ? form::implicitParticle : form::implicitMixture;
    }

    // A run that starts after t = 0 continues an earlier one from the DEM restart of its start time.
    bool continuesFromRestart(const Foam::Time& runTime)
    {
        return runTime.value() > 0;
    }

    Foam::fileName restartName(const Foam::Time& runTime)
    {
        return "../DEM/restart/liggghts.restart." + runTime.timeName();
    }

    // A run continued from a written time reads the DEM restart of that time.
    // The force fix of liggghts-case/coupling.lmp follows particleDrag through couplingForceFix.
    Foam::List<Foam::Pair<Foam::string>> demVariables
    (
        const Foam::Time& runTime,
        bool implicitDrag,
        label contactForceEvery
    )
    {
        using namespace Foam;
        List<Pair<string>> vars;
        // The DEM-step contact force (fix contactForceDem of coupling.lmp) costs an atom-style
        // variable evaluation per particle and sampled DEM step: only runs whose diagnostics ask
        // for it define it, sampled every contactForceEvery DEM steps.
        vars.append(Pair<string>("contactForceDem", contactForceEvery > 0 ? "1" : "0"));
        vars.append(Pair<string>("contactForceEvery", Foam::name(max(contactForceEvery, 1))));
        vars.append
        (
            Pair<string>
            (
                "couplingForceFix",
                implicitDrag ? "couple/cfd/force/implicit CrankNicolson 1.0" : "couple/cfd/force"
            )
        );
        if (continuesFromRestart(runTime))
        {
            const fileName restart(restartName(runTime));
            if (!isFile(restart))
            {
                FatalErrorInFunction
                    << "Starting at time " << runTime.timeName() << " needs the DEM restart "
                    << restart << " written with that time folder; it is missing."
                    << exit(FatalError);
            }
            Info<< "Continuing the DEM from " << restart << endl;
            vars.append(Pair<string>("restartFile", restart));
        }
        return vars;
    }

    Foam::scalar seconds(const Foam::clockTime& clock)
    {
        return clock.elapsedTime();
    }
}


Foam::cfdDemCoupling::cfdDemCoupling
(
    const fvMesh& mesh,
    const dimensionedScalar& rho,
    const dimensionedScalar& nu
)
:
    mesh_(mesh),
    dict_
    (
        IOobject
        (
            "couplingProperties",
            mesh.time().constant(),
            mesh,
            IOobject::MUST_READ,
            IOobject::NO_WRITE
        )
    ),
    couplingInterval_(readInterval(checkedCouplingKeywords(dict_))),
    rateForm_(rateForm(readRateForm(dict_))),
    voidage_(voidFractionModel::New(dict_, mesh)),
    interpolation_(interpolationModel::New(dict_, mesh)),
    forces_
    (
        checkedSetup(dict_, [&] { return coupling::new_force_set(rho.value(), nu.value()); })
    ),
    forceModels_(forceModel::NewList(dict_, mesh, *forces_)),
    needs_(forces_->needs()),
    particleDrag_(readParticleDrag(dict_)),
    dem_
    (
        checkedScript(dict_),
        demVariables
        (
            mesh.time(),
            implicitDrag(),
            contactForceSampleInterval(dict_, couplingInterval_, mesh, rho.value())
        ),
        implicitDrag(),
        couplingInterval_
    ),
    startTimeName_(mesh.time().timeName()),
    localBounds_(mesh.points(), false),
    search_(mesh, polyMesh::FACE_PLANES),
    particles_(mesh)
{
    localBounds_.inflate(1e-6);
    const scalar cfdStep = mesh.time().deltaTValue();
    const scalar demStep = dem_.demTimeStep();
    // Tested first: the advice below divides by it (floating-point trap).
    if (!(demStep > 0))
    {
        FatalIOErrorInFunction(dict_)
            << "The DEM timestep of " << readScript(dict_) << " (demScript in " << dict_.name()
            << ") is " << demStep << " s: it must be > 0 (LIGGGHTS' timestep command)"
            << exit(FatalIOError);
    }
    if (mag(couplingInterval_*demStep - cfdStep) > 1e-9*cfdStep)
    {
        FatalIOErrorInFunction(dict_)
            << "CFD deltaT " << cfdStep << " s (system/controlDict) is not couplingInterval "
            << couplingInterval_ << " x DEM timestep " << demStep << " s (" << readScript(dict_)
            << ") = " << couplingInterval_*demStep << " s." << nl
            << "Set couplingInterval to " << cfdStep/demStep
            << " or change one of the two time steps." << exit(FatalIOError);
    }
    if (continuesFromRestart(mesh.time()))
    {
        if (dem_.restoreForcesOfRestart())
        {
            Info<< "Continuing the DEM with the force and torque of its restart" << nl;
        }
        else
        {
            WarningInFunction
                << "The DEM restart of time " << mesh.time().timeName() << " has no stored"
                << " forces (written by an older build): its first step starts from the"
                << " forces LIGGGHTS recomputes, without the implicit-drag increment." << nl;
        }
    }
    if (needs_.fluid_acceleration)
    {
        DUDt_.reset(new fluidAcceleration(mesh));
    }
    if (dict_.found("diagnostics"))
    {
        diagnostics_.reset
        (
            new couplingDiagnostics
            (
                mesh, dict_.subDict("diagnostics"), rho.value(), dem_.hasContactForce()
            )
        );
    }

    Info<< "Coupling: " << couplingInterval_ << " DEM steps of " << demStep
        << " s per CFD step of " << cfdStep << " s" << nl << endl;

}


Foam::particleSlots Foam::cfdDemCoupling::slots() const
{
    particleSlots slots;
    slots.n = cells_.size();
    slots.positions = dem_.positions();
    slots.velocities = dem_.velocities();
    slots.radii = dem_.radii();
    slots.cells = cells_.cdata();
    return slots;
}


void Foam::cfdDemCoupling::resize(label nSlots)
{
    if (cells_.size() != nSlots)
    {
        cells_.setSize(nSlots, -1);
        particleVoidfraction_.setSize(nSlots, 1);
        pressureGradient_.setSize(needs_.pressure_gradient ? nSlots : 0, Zero);
        fluidAcceleration_.setSize(needs_.fluid_acceleration ? nSlots : 0, Zero);
    }
}


Foam::label Foam::cfdDemCoupling::findHostCell(const point& p, label previous) const
{
    // Face planes: exact for the convex cells of these meshes and far cheaper than tets.
    constexpr polyMesh::cellDecomposition mode = polyMesh::FACE_PLANES;
    if (previous >= 0)
    {
        // Most particles stay in their cell, or move to a neighbour, within one CFD step.
        if (mesh_.pointInCell(p, previous, mode)) return previous;
        for (const label neighbour : mesh_.cellCells()[previous])
        {
            if (mesh_.pointInCell(p, neighbour, mode)) return neighbour;
        }
    }
    // A point outside this rank's own box cannot be in its cells: in parallel this spares the
    // octree search for every particle another rank holds.
    if (!localBounds_.contains(p)) return -1;
    // The octree of the cells (built on the first call, kept for the static mesh): polyMesh's
    // own FACE_PLANES search scans every cell, twice for a point outside the mesh.
    return search_.findCell(p, -1, true);
}


void Foam::cfdDemCoupling::locate(const particleSlots& slots)
{
    label present = 0, found = 0;
    for (label i = 0; i < slots.n; ++i)
    {
        if (slots.radii[i] <= 0)
        {
            cells_[i] = -1;
            continue;
        }
        ++present;
        const point p(slots.positions[3*i], slots.positions[3*i + 1], slots.positions[3*i + 2]);
        cells_[i] = findHostCell(p, cells_[i]);
        if (cells_[i] >= 0) ++found;
    }

    if (Pstream::parRun())
    {
        // A point on a processor face may be claimed by both sides: the highest rank keeps it.
        // Every rank gets every slot's owner, so each counts the particles found on any rank
        // itself (no reduction of the count).
        labelList owner(slots.n, -1);
        forAll(owner, i)
        {
            if (cells_[i] >= 0) owner[i] = Pstream::myProcNo();
        }
        Pstream::listCombineGather(owner, maxEqOp<label>());
        Pstream::listCombineScatter(owner);
        found = 0;
        forAll(owner, i)
        {
            if (cells_[i] >= 0 && owner[i] != Pstream::myProcNo()) cells_[i] = -1;
            if (owner[i] >= 0) ++found;
        }
    }
    nParticles_ = present;
    nLost_ = present - found;
}


void Foam::cfdDemCoupling::evolve
(
    volScalarField& voidfraction,
    const volVectorField& U,
    const volVectorField& gradp,
    const surfaceScalarField& phi,
    volVectorField& Us,
    volScalarField& Ksl,
    volVectorField& explicitSource,
    bool advanceDem
)
{
    clockTime clock;

    // 1. DEM: advance with the forces of the previous step.
    if (advanceDem)
    {
        dem_.run(couplingInterval_);
    }
    const label nSlots = dem_.pull();
    times_.dem = seconds(clock);

    // 2. Locate.
    resize(nSlots);
    const particleSlots slots(this->slots());
    locate(slots);
    if (nLost_ > 0)
    {
        nLostTotal_ = max(nLostTotal_, nLost_);
    }
    times_.locate = seconds(clock) - times_.dem;

    // 3. Voidage.
    voidTotals_ = voidage_->compute(slots, voidfraction, particleVoidfraction_);
    times_.voidage = seconds(clock) - times_.dem - times_.locate;

    // 4. Interpolation and forces, only of the fields the enabled forces read.
    // Straight into the DEM's array: with implicit drag LIGGGHTS takes it as uf.
    rust::Slice<double> fluidVelocity(dem_.fluidVelocity(), size_t(3*nSlots));
    const auto vectorsOf = [](vectorField& f)
    {
        return particleVectors{reinterpret_cast<double*>(f.data()), size_t(3*f.size())};
    };
    UPtrList<const volVectorField> fields(3);
    List<particleVectors> outs(3);
    label nFields = 0;
    fields.set(nFields, &U);
    outs[nFields++] = particleVectors{fluidVelocity.data(), fluidVelocity.size()};
    if (needs_.pressure_gradient)
    {
        fields.set(nFields, &gradp);
        outs[nFields++] = vectorsOf(pressureGradient_);
    }
    if (needs_.fluid_acceleration)
    {
        fields.set(nFields, &DUDt_->compute(U, phi, voidfraction, advanceDem));
        outs[nFields++] = vectorsOf(fluidAcceleration_);
    }
    fields.resize(nFields);
    outs.resize(nFields);
    // One call for all: sizeWeighted searches once and sums over the ranks once.
    interpolation_->interpolate(fields, slots, outs);
    times_.interpolate = seconds(clock) - times_.dem - times_.locate - times_.voidage;
    rust::Slice<double> force(dem_.force(), size_t(3*nSlots));
    const scalar dt = mesh_.time().deltaTValue();
    forceTotals_ = checkedStep("fluid forces", [&]
    {
        return forces_->compute
        (
            slots.positionSlice(), slots.velocitySlice(), slots.radiusSlice(), slots.cellSlice(),
            rust::Slice<const double>(fluidVelocity.data(), fluidVelocity.size()),
            flat(particleVoidfraction_), flat(pressureGradient_),
            flat(fluidAcceleration_), dt, force
        );
    });

    // A continued run's start state is not pushed (below): LIGGGHTS keeps the arrays of its
    // restart, those the uninterrupted run pushed at this time. The force they make up is the
    // one its next DEM steps feel, so the diagnostics (contact force of the next step) and the
    // start particle file take that force rather than the one just recomputed.
    const bool pushes = advanceDem || !continuesFromRestart(mesh_.time());
    if (!pushes)
    {
        vectorField interpolated(nSlots);
        std::copy
        (
            dem_.fluidVelocity(), dem_.fluidVelocity() + 3*nSlots,
            flatMutable(interpolated).data()
        );
        dem_.pullPushedArrays();
        vectorField total(nSlots);
        checkedStep("force of the DEM restart", [&]
        {
            coupling::total_of_implicit_split
            (
                rust::Slice<const double>(dem_.force(), size_t(3*nSlots)),
                rust::Slice<const double>(dem_.dragCoefficient(), size_t(nSlots)),
                rust::Slice<const double>(dem_.fluidVelocity(), size_t(3*nSlots)),
                slots.velocitySlice(), flatMutable(total)
            );
        });
        std::copy(flat(total).begin(), flat(total).end(), dem_.force());
        std::copy(flat(interpolated).begin(), flat(interpolated).end(), dem_.fluidVelocity());
    }

    const scalar forcesDone = seconds(clock);

    // 5. Exchange fields for the semi-implicit fluid momentum equation.
    checkedStep("exchange fields", [&]
    {
        forces_->exchange_fields
        (
            slots.velocitySlice(), slots.radiusSlice(), slots.cellSlice(), flat(mesh_.V().field()),
            flatMutable(Ksl.primitiveFieldRef()), flatMutable(Us.primitiveFieldRef()),
            flatMutable(explicitSource.primitiveFieldRef())
        );
    });
    // Models that spread the particle volume spread the exchange fields too when asked
    // (diffusion smoothExchange yes); collective, so every rank calls it.
    voidage_->smoothExchange(Ksl, Us);
    // The fluid equations take Ksl and the explicit source as cell values alone; their
    // boundary values (a processor-patch exchange each) are made for the written fields
    // only. Us has its boundary values every step: the solid flux of voidfractionRate
    // interpolates it to the faces.
    Us.correctBoundaryConditions();
    if (mesh_.time().writeTime())
    {
        Ksl.correctBoundaryConditions();
        explicitSource.correctBoundaryConditions();
    }
    const std::array<double, 3> momentum = checkedStep("momentum balance", [&]
    {
        return coupling::fluid_momentum_source
        (
            flat(mesh_.V().field()), flat(Ksl.primitiveField()), flat(Us.primitiveField()),
            flat(U.primitiveField()), flat(explicitSource.primitiveField())
        );
    });
    fluidMomentum_ = vector(momentum[0], momentum[1], momentum[2]);
    sumOverRanks();

    const scalar exchangeDone = seconds(clock);
    times_.exchange = exchangeDone - forcesDone;
    if (diagnostics_.valid())
    {
        const rust::Slice<const double> demContactForce
        (
            dem_.hasContactForce()
          ? rust::Slice<const double>(dem_.contactForceMagnitude(), size_t(nSlots))
          : rust::Slice<const double>()
        );
        diagnostics_->update
        (
            slots, rust::Slice<const double>(dem_.force(), size_t(3*nSlots)), demContactForce,
            voidfraction, advanceDem
        );
    }

    // Particle file of a write time; the start state's is kept for writeStartParticles(), so
    // that a -checkCase run writes nothing.
    if (advanceDem && mesh_.time().writeTime())
    {
        particles_.write(slots, dem_.force(), dem_.fluidVelocity(), particleVoidfraction_);
    }
    else if (!advanceDem)
    {
        startForce_ = vectorField(nSlots);
        startFluidVelocity_ = vectorField(nSlots);
        std::copy(dem_.force(), dem_.force() + 3*nSlots, flatMutable(startForce_).data());
        std::copy
        (
            dem_.fluidVelocity(), dem_.fluidVelocity() + 3*nSlots,
            flatMutable(startFluidVelocity_).data()
        );
    }

    if (pushes && implicitDrag())
    {
        checkedStep("implicit drag", [&]
        {
            forces_->split_for_implicit_drag
            (
                particleDrag_ == particleDragForm::implicitMixture,
                flat(particleVoidfraction_), slots.velocitySlice(), force, fluidVelocity,
                rust::Slice<double>(dem_.dragCoefficient(), size_t(nSlots))
            );
        });
    }
    // A continued run's start state keeps the arrays the DEM restart brought back (dragforce,
    // Ksl, uf: what the uninterrupted run pushed at this time, computed with the fluid of the
    // step before); pushing the ones just recomputed from the written fluid would differ.
    if (pushes)
    {
        dem_.push();
    }
    times_.forces = seconds(clock) - times_.dem - times_.locate - times_.voidage;
    times_.diagnostics = seconds(clock) - exchangeDone;

}


namespace
{
    // Combines two ranks' step totals: every entry adds up but the last, the peak solid
    // fraction, which is the larger of the two.
    struct stepTotalsOp
    {
        void operator()(Foam::scalarList& x, const Foam::scalarList& y) const
        {
            const Foam::label last = x.size() - 1;
            for (Foam::label i = 0; i < last; ++i) x[i] += y[i];
            x[last] = Foam::max(x[last], y[last]);
        }
    };
}


void Foam::cfdDemCoupling::sumOverRanks()
{
    if (!Pstream::parRun()) return;
    // The step's totals in one reduction, not one per value: every reduction is a round trip
    // through the ranks, and the first of a stage waits for the slowest rank. The sums go the
    // way reduce(sumOp) takes them (the same gather tree), so each total has the bits of its
    // own reduction. The cell count travels as a scalar: exact below 2^53.
    scalarList totals(16);
    label n = 0;
    for (int c = 0; c < 3; ++c) totals[n++] = fluidMomentum_[c];
    for (int c = 0; c < 3; ++c)
    {
        totals[n++] = forceTotals_.drag[c];
        totals[n++] = forceTotals_.total[c];
        totals[n++] = forceTotals_.exchanged[c];
    }
    totals[n++] = voidTotals_.particle_volume;
    totals[n++] = voidTotals_.clipped_volume;
    totals[n++] = scalar(voidTotals_.clipped_cells);
    totals[n++] = voidTotals_.max_solid_fraction;
    Pstream::combineGather(totals, stepTotalsOp());
    Pstream::combineScatter(totals);

    n = 0;
    for (int c = 0; c < 3; ++c) fluidMomentum_[c] = totals[n++];
    for (int c = 0; c < 3; ++c)
    {
        forceTotals_.drag[c] = totals[n++];
        forceTotals_.total[c] = totals[n++];
        forceTotals_.exchanged[c] = totals[n++];
    }
    voidTotals_.particle_volume = totals[n++];
    voidTotals_.clipped_volume = totals[n++];
    voidTotals_.clipped_cells = size_t(totals[n++]);
    voidTotals_.max_solid_fraction = totals[n++];
}


void Foam::cfdDemCoupling::writeStartParticles()
{
    if (startForce_.size() == cells_.size() && !particles_.written())
    {
        particles_.write
        (
            slots(), flat(startForce_).data(), flat(startFluidVelocity_).data(),
            particleVoidfraction_
        );
    }
    startForce_.clear();
    startFluidVelocity_.clear();
}


void Foam::cfdDemCoupling::finishStep(scalar fluidWallTime)
{
    times_.fluid = fluidWallTime;
    writeRow();
}


void Foam::cfdDemCoupling::writeRow()
{
    const scalarField& alpha = mesh_.lookupObject<volScalarField>("voidfraction").primitiveField();
    const scalar alphaLo = gMin(alpha);
    const scalar alphaHi = gMax(alpha);
    // Solid volume held by the voidage field: with the clipped volume it must equal the particle volume.
    const scalar fieldSolidVolume = gSum((1 - alpha)*mesh_.V().field());
    if (!Pstream::master()) return;
    if (!csv_.valid())
    {
        // Opened at the first step, so that a -checkCase run writes nothing.
        csv_ = newLogFile(mesh_.time(), startTimeName_, "coupling");
        csv_()
            << "time,nParticles,nLost,alphaMin,alphaMax,solidVolume,fieldSolidVolume,clippedVolume,clippedCells,"
            << "maxSolidFractionUnclipped,dragX,dragY,dragZ,forceX,forceY,forceZ,"
            << "fluidMomentumX,fluidMomentumY,fluidMomentumZ,momentumBalanceError,"
            << "wallDEM,wallLocate,wallVoidage,wallForces,wallFluid,"
            << "wallInterpolate,wallExchange,wallDiagnostics" << nl;
    }

    const vector exchanged(forceTotals_.exchanged[0], forceTotals_.exchanged[1], forceTotals_.exchanged[2]);
    // The fluid receives minus what the particles receive.
    const scalar scale = max(mag(exchanged), VSMALL);
    const scalar balance = mag(fluidMomentum_ + exchanged)/scale;

    OFstream& os = csv_();
    os  << mesh_.time().value() << ',' << nParticles_ << ',' << nLost_ << ','
        << alphaLo << ',' << alphaHi << ','
        << voidTotals_.particle_volume << ',' << fieldSolidVolume << ',' << voidTotals_.clipped_volume << ','
        << voidTotals_.clipped_cells << ',' << voidTotals_.max_solid_fraction << ','
        << forceTotals_.drag[0] << ',' << forceTotals_.drag[1] << ',' << forceTotals_.drag[2] << ','
        << forceTotals_.total[0] << ',' << forceTotals_.total[1] << ',' << forceTotals_.total[2] << ','
        << fluidMomentum_.x() << ',' << fluidMomentum_.y() << ',' << fluidMomentum_.z() << ','
        << balance << ','
        << times_.dem << ',' << times_.locate << ',' << times_.voidage << ',' << times_.forces << ','
        << times_.fluid << ',' << times_.interpolate << ',' << times_.exchange << ','
        << times_.diagnostics << nl;
    os.flush();
}


Foam::tmp<Foam::volScalarField> Foam::cfdDemCoupling::voidfractionRate
(
    const volScalarField& voidfraction,
    const volVectorField& Us
) const
{
    switch (rateForm_)
    {
        case rateForm::timeDerivative:
            return fvc::ddt(voidfraction);
        case rateForm::solidFlux:
            return fvc::div(fvc::flux((1 - voidfraction)*Us));
        default:
            return tmp<volScalarField>::New
            (
                IOobject("voidfractionRate", mesh_.time().timeName(), mesh_),
                mesh_,
                dimensionedScalar("zero", dimless/dimTime, Zero)
            );
    }
}


void Foam::cfdDemCoupling::writeRestart()
{
    // Written at the CFD write times, so that the two restart together.
    const fileName dir("../DEM/restart");
    if (Pstream::master()) mkDir(dir);
    dem_.saveForcesForRestart();
    dem_.command("write_restart " + std::string(restartName(mesh_.time())));
}

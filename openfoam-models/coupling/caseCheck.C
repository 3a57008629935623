#include "caseCheck.H"
#include "wallFvPatch.H"
#include "Pstream.H"
#include "ops.H"
#include <map>

namespace
{
    using namespace Foam;

    // Largest d/dx each voidage model is meant for (PCM: volume errors grow past 0.5 and the
    // fraction goes negative at 1.24 for one sphere in a cube; divided spreads over about one
    // cell; diffusion has no upper limit of its own).
    scalar supportedRatio(const word& model)
    {
        if (model == "centre") return 0.5;
        if (model == "divided") return 1.0;
        return GREAT;
    }

    struct sizeClass
    {
        label count = 0;
        label located = 0;
        scalar cellSizeSum = 0;
    };

}


void Foam::checkCase
(
    const fvMesh& mesh,
    const cfdDemCoupling& coupling,
    const volScalarField& voidfraction,
    const volVectorField& U,
    const dimensionedScalar& rho,
    const dimensionedScalar& nu
)
{
    const scalarField cellSize(cbrt(mesh.V().field()));
    const label nCells = returnReduce(mesh.nCells(), sumOp<label>());
    Info<< nl << "Case check" << nl
        << "    mesh: " << nCells << " cells, cell size " << gMin(cellSize) << " .. "
        << gMax(cellSize) << " m" << nl;

    // Size classes: diameters equal to 1e-6 relative are one class.
    const particleSlots slots(coupling.slots());
    std::map<long long, sizeClass> classes;
    for (label i = 0; i < slots.n; ++i)
    {
        if (slots.radii[i] <= 0) continue;
        const scalar d = 2*slots.radii[i];
        sizeClass& c = classes[static_cast<long long>(std::llround(d*1e9))];
        ++c.count;
        if (slots.cells[i] >= 0)
        {
            ++c.located;
            c.cellSizeSum += cellSize[slots.cells[i]];
        }
    }

    const word model(coupling.voidage().type());
    const scalar alphaMin =
        coupling.dict().subOrEmptyDict(model + "Props").getOrDefault<scalar>("alphaMin", 0.3);
    const scalar dtCfd = mesh.time().deltaTValue();
    const scalar dtDem = coupling.dem().demTimeStep();
    scalar youngs = 0, poisson = 0, density = 0;
    const bool haveMaterial =
        coupling.dem().variable("youngs", youngs) && coupling.dem().variable("poisson", poisson)
     && (coupling.dem().variable("rhop", density) || coupling.dem().variable("rho_p", density));
    // LIGGGHTS takes a negative density without a word (the particles' mass then points up).
    if (haveMaterial && !(density > 0))
    {
        FatalIOErrorInFunction(coupling.dict())
            << "The particle density of the DEM script (variable rhop or rho_p, read by demScript"
            << " of " << coupling.dict().name() << ") is " << density << " kg/m3: it must be > 0"
            << exit(FatalIOError);
    }

    label total = 0, located = 0;
    Info<< "    particles: " << (classes.empty() ? "none yet" : "") << nl;
    for (auto& entry : classes)
    {
        const scalar d = entry.first*1e-9;
        sizeClass c = entry.second;
        reduce(c.located, sumOp<label>());
        reduce(c.cellSizeSum, sumOp<scalar>());
        total += c.count;
        located += c.located;
        const scalar dx = c.located ? c.cellSizeSum/c.located : gAverage(cellSize);
        const scalar ratio = d/dx;
        // Stokes response time of the particle (density from the DEM script when it names it).
        const scalar rhoP = density > 0 ? density : 2*rho.value();
        const scalar tauP = rhoP*d*d/(18*nu.value()*rho.value());
        Info<< "      d = " << d << " m: " << c.count << " particles, d/dx = " << ratio
            << ", voidage " << model;
        if (model == "diffusion")
        {
            const scalar threshold = coupling.dict().subDict("diffusionProps")
                .getOrDefault<scalar>("sizeRatioThreshold", 0.2);
            Info<< (ratio >= threshold ? " (diffused)" : " (PCM branch)");
        }
        // The shortest response time the run can meet: the viscous Ergun drag of a packed
        // bed at the voidage model's alphaMin, m_p/k_d = rho_p d^2 alpha_f/(150 alpha_s mu).
        const scalar tauBed =
            rhoP*d*d*alphaMin/(150*(1 - alphaMin)*nu.value()*rho.value());
        Info<< ", response time " << tauP << " s = " << tauP/dtCfd << " CFD steps"
            << " (packed at alphaMin " << alphaMin << ": " << tauBed/dtCfd << ")";
        // Stability of a bed moving as a whole (docs/robustness.md, finding 1): continuity
        // makes the fluid counter-flow and the pressure follow the drag, so a particle
        // relaxing by r = 1 - exp(-dt/tau) towards a fluid state one step old amplifies the
        // motion unless r < 2 alpha_f^2 (forward Euler over the step, explicit: dt/tau < 2
        // alpha_f^2). implicitMixture linearises that mode, and the DEM integrates it backward
        // Euler (CrankNicolson 1.0): no limit of its own.
        const scalar a2 = 2*sqr(alphaMin);
        scalar limit = GREAT;
        if (coupling.particleDrag() == cfdDemCoupling::particleDragForm::explicitForce)
        {
            limit = a2*tauBed;
        }
        else if
        (
            coupling.particleDrag() == cfdDemCoupling::particleDragForm::implicitParticle
         && a2 < 1
        )
        {
            limit = -tauBed*log(1 - a2);
        }
        if (dtCfd > limit)
        {
            WarningInFunction
                << "CFD deltaT " << dtCfd << " s exceeds " << limit << " s, the stability limit "
                << "of particleDrag "
                << (coupling.particleDrag() == cfdDemCoupling::particleDragForm::explicitForce
                    ? "explicit" : "implicit")
                << " for d = " << d << " m particles in a bed packed to alphaMin " << alphaMin
                << " (response time " << tauBed << " s): dense regions may blow up. Use "
                << "particleDrag implicitMixture or a shorter deltaT." << endl;
        }
        if (haveMaterial)
        {
            const scalar G = youngs/(2*(1 + poisson));
            const scalar rayleigh = constant::mathematical::pi*0.5*d*sqrt(rhoP/G)/(0.1631*poisson + 0.8766);
            Info<< ", DEM step = " << dtDem/rayleigh << " Rayleigh times";
            if (dtDem > 0.3*rayleigh)
            {
                WarningInFunction
                    << "DEM timestep " << dtDem << " s is " << dtDem/rayleigh
                    << " Rayleigh times for d = " << d << " m: keep it below 0.2-0.3." << endl;
            }
        }
        Info<< nl;
        if (ratio > supportedRatio(model))
        {
            WarningInFunction
                << "d/dx = " << ratio << " for d = " << d << " m is beyond what voidFractionModel "
                << model << " supports (" << supportedRatio(model) << "): use "
                << (ratio > 1 ? "diffusion" : "divided or diffusion") << " for particles this size."
                << endl;
        }
    }
    if (total > 0 && located == 0)
    {
        FatalErrorInFunction
            << "None of the " << total << " particles lies inside the CFD mesh: check that the DEM "
            << "and CFD geometries share one coordinate system and units (m)." << exit(FatalError);
    }
    if (located < total)
    {
        WarningInFunction
            << total - located << " of " << total << " particles lie outside the CFD mesh; they get "
            << "no fluid force and are counted as lost in the coupling log." << endl;
    }
    Info<< "    coupling: CFD step " << dtCfd << " s = " << coupling.couplingInterval()
        << " DEM steps of " << dtDem << " s" << nl;
    // Fields (about 40 doubles per cell with the solver's matrices) and the particle arrays.
    const scalar megabytes = (40.0*8*nCells + 120.0*8*max(total, 1))/1048576;
    Info<< "    memory estimate: " << megabytes << " MB per run (plus the DEM's own)" << nl << endl;
}


void Foam::checkVoidfractionBoundaries(const volScalarField& alpha, const volVectorField& U)
{
    forAll(alpha.boundaryField(), patchi)
    {
        const fvPatchScalarField& pf = alpha.boundaryField()[patchi];
        const word& name = pf.patch().name();
        // Processor patches differ from rank to rank in number (a middle rank of a 1 x 1 x 3
        // split has two): their reductions would pair up wrongly and hang the run. They hold
        // the neighbour's cell values, not boundary conditions. Every other patch is on every
        // rank, so all ranks reduce the same patches, also where this rank holds none of a
        // patch's faces (gMin of an empty field is +GREAT there).
        if (pf.patch().coupled()) continue;
        const scalar lowest = gMin(pf), highest = gMax(pf);
        if (lowest <= 0 || highest > 1 + SMALL)
        {
            FatalErrorInFunction
                << "voidfraction on patch " << name << " has values in [" << lowest << ", "
                << highest << "]: a fluid fraction must lie in (0, 1]. Set it in 0/voidfraction."
                << exit(FatalError);
        }
        const fvPatchVectorField& up = U.boundaryField()[patchi];
        // A prescribed velocity on a non-wall patch is an inlet (its value may still be
        // zero at the start of a ramp).
        const bool inflow = up.fixesValue() && !isA<wallFvPatch>(up.patch());
        if (inflow && !pf.fixesValue())
        {
            FatalErrorInFunction
                << "Fluid enters through patch " << name << " but voidfraction there is "
                << pf.type() << ": make it fixedValue (1 for particle-free inflow) in "
                << "0/voidfraction, or the inflow's fluid fraction is undefined."
                << exit(FatalError);
        }
    }
}

/*---------------------------------------------------------------------------*\
Application
    cfdDemPisoFoam

Description
    Transient incompressible fluid with DEM particles (LIGGGHTS in-process):
    volume-averaged PISO, model A, laminar, semi-implicit drag. The coupling
    physics (voidage, interpolation, forces, exchange fields) is computed by
    the Rust library behind the models selected in
    constant/couplingProperties; see docs/models.md.

    p is the kinematic pressure with the hydrostatic part removed,
    (p - rho_f g.x)/rho_f; the particles' buoyancy comes from the Archimedes
    force model.

Usage
    cd CFD && cfdDemPisoFoam [-parallel]

\*---------------------------------------------------------------------------*/

// The LIGGGHTS wrapper keeps its headers to itself, so fvCFD.H can come first here.
#include "fvCFD.H"
#include "pisoControl.H"
#include "cfdDemCoupling.H"
#include "caseCheck.H"
#include "clockTime.H"

int main(int argc, char *argv[])
{
    argList::addNote
    (
        "Coupled CFD-DEM (OpenFOAM + LIGGGHTS) with the coupling physics in Rust"
    );

    argList::addBoolOption
    (
        "checkCase",
        "check the case (mesh, particles, models, time steps) and stop before the first step"
    );

    #include "postProcess.H"
    #include "addCheckCaseOptions.H"
    #include "setRootCaseLists.H"
    #include "createTime.H"
    #include "createMesh.H"
    #include "createPisoControl.H"
    #include "createFields.H"

    // Before LIGGGHTS starts, so that a refused case keeps the last run's DEM output.
    checkVoidfractionBoundaries(voidfraction, U);
    cfdDemCoupling coupling(mesh, rho, nu);
    // Forces of the start state, so that the first DEM steps feel the fluid (and a continued run
    // starts from the same forces as the uninterrupted one).
    coupling.evolve(voidfraction, U, fvc::grad(p), phi, Us, Ksl, explicitSource, false);
    checkCase(mesh, coupling, voidfraction, U, rho, nu);
    if (args.found("checkCase"))
    {
        Info<< "Case check done (-checkCase): no time step run.\nEnd\n" << endl;
        return 0;
    }
    coupling.writeStartParticles();

    const scalar startTime = runTime.value();
    const scalar endTime = runTime.endTime().value();
    clockTime wallClock;

    Info<< "\nStarting time loop\n" << endl;

    while (runTime.loop())
    {
        // grad p of the step's start, for the particles and the momentum predictor alike.
        const volVectorField gradp(fvc::grad(p));
        coupling.evolve(voidfraction, U, gradp, phi, Us, Ksl, explicitSource);

        clockTime fluidClock;
        #include "UEqn.H"
        const volScalarField voidfractionRate(coupling.voidfractionRate(voidfraction, Us));
        while (piso.correct())
        {
            #include "pEqn.H"
        }
        coupling.finishStep(fluidClock.elapsedTime());

        if (runTime.writeTime())
        {
            coupling.writeRestart();
        }
        runTime.write();

        const scalar elapsed = wallClock.elapsedTime();
        const scalar done = (runTime.value() - startTime)/max(endTime - startTime, VSMALL);
        const auto& t = coupling.times();
        Info<< "Time = " << runTime.timeName()
            << "  " << label(100*done) << "%  ETA " << label(elapsed*(1 - done)/max(done, VSMALL)) << " s"
            << "  particles " << coupling.nParticles() << " (lost " << coupling.nLost() << ")"
            << "  wall s: DEM " << t.dem << " locate+voidage " << t.locate + t.voidage
            << " forces " << t.forces << " fluid " << t.fluid << endl;
    }

    Info<< "ExecutionTime = " << runTime.elapsedCpuTime() << " s"
        << "  ClockTime = " << runTime.elapsedClockTime() << " s" << nl << endl;
    Info<< "End\n" << endl;

    return 0;
}

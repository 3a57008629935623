Info<< "Reading transportProperties\n" << endl;
IOdictionary transportProperties
(
    IOobject
    (
        "transportProperties",
        runTime.constant(),
        mesh,
        IOobject::MUST_READ_IF_MODIFIED,
        IOobject::NO_WRITE
    )
);
const dimensionedScalar nu("nu", dimViscosity, transportProperties);
const dimensionedScalar rho("rho", dimDensity, transportProperties);
// Checked here, so that the error names this file (the coupling would report couplingProperties).
for (const dimensionedScalar* property : {&nu, &rho})
{
    if (!(property->value() > 0))
    {
        FatalIOErrorInFunction(transportProperties)
            << property->name() << " " << property->value() << " in "
            << transportProperties.name() << " must be > 0" << exit(FatalIOError);
    }
}

Info<< "Reading field p (kinematic, hydrostatic part removed)\n" << endl;
volScalarField p
(
    IOobject("p", runTime.timeName(), mesh, IOobject::MUST_READ, IOobject::AUTO_WRITE),
    mesh
);

Info<< "Reading field U (interstitial)\n" << endl;
volVectorField U
(
    IOobject("U", runTime.timeName(), mesh, IOobject::MUST_READ, IOobject::AUTO_WRITE),
    mesh
);

Info<< "Reading field voidfraction\n" << endl;
volScalarField voidfraction
(
    IOobject("voidfraction", runTime.timeName(), mesh, IOobject::MUST_READ, IOobject::AUTO_WRITE),
    mesh
);

Info<< "Reading field Us\n" << endl;
volVectorField Us
(
    IOobject("Us", runTime.timeName(), mesh, IOobject::MUST_READ, IOobject::AUTO_WRITE),
    mesh
);

Info<< "Reading field Ksl\n" << endl;
volScalarField Ksl
(
    IOobject("Ksl", runTime.timeName(), mesh, IOobject::MUST_READ, IOobject::AUTO_WRITE),
    mesh
);

// Reaction of the explicitly coupled forces (virtual mass), N/m^3.
volVectorField explicitSource
(
    IOobject("explicitSource", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
    mesh,
    dimensionedVector("zero", dimForce/dimVolume, Zero)
);

// Superficial volumetric flux: (alpha_f U) . S
Info<< "Creating face flux phi = alpha_f U . S\n" << endl;
surfaceScalarField phi
(
    IOobject("phi", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT, IOobject::AUTO_WRITE),
    fvc::flux(voidfraction*U)
);

label pRefCell = 0;
scalar pRefValue = 0.0;
setRefCell(p, piso.dict(), pRefCell, pRefValue);
mesh.setFluxRequired(p.name());

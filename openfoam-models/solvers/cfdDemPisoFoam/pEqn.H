// Pressure correction: U = HbyA - rAU alpha_f grad p, and continuity
// ddt(alpha_f) + div(alpha_f U) = 0 gives
// laplacian(alpha_f^2 rAU, p) = div(alpha_f HbyA) + ddt(alpha_f).
{
    const volScalarField rAU(1.0/UEqn.A());
    const surfaceScalarField alphaf(fvc::interpolate(voidfraction));
    const surfaceScalarField alphaRAUf("(alpha2*rAU)", sqr(alphaf)*fvc::interpolate(rAU));
    volVectorField HbyA(constrainHbyA(rAU*UEqn.H(), U, p));
    surfaceScalarField phiHbyA("phiHbyA", alphaf*fvc::flux(HbyA));

    while (piso.correctNonOrthogonal())
    {
        fvScalarMatrix pEqn
        (
            fvm::laplacian(alphaRAUf, p) == fvc::div(phiHbyA) + voidfractionRate
        );
        pEqn.setReference(pRefCell, pRefValue);
        pEqn.solve(mesh.solver(p.select(piso.finalInnerIter())));

        if (piso.finalNonOrthogonalIter())
        {
            phi = phiHbyA - pEqn.flux();
        }
    }

    #include "continuityErrs.H"

    U = HbyA - rAU*voidfraction*fvc::grad(p);
    U.correctBoundaryConditions();
}

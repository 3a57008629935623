// Volume-averaged continuity error: ddt(alpha_f) + div(phi) should vanish.
{
    const volScalarField contErr(voidfractionRate + fvc::div(phi));
    const scalar sumLocalContErr =
        runTime.deltaTValue()*mag(contErr)().weightedAverage(mesh.V()).value();
    Info<< "time step continuity errors : sum local = " << sumLocalContErr << endl;
}

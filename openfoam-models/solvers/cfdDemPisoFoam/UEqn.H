// Volume-averaged momentum, model A (Zhou et al. 2010 set II): the pressure gradient acts on the
// fluid as -alpha_f grad p and on the particles as -V_p grad p. Written for the interstitial U with
// the continuity error subtracted; drag is implicit in U through Ksl (semi-implicit coupling), so
// the step stays stable when deltaT exceeds the particle response time.
fvVectorMatrix UEqn
(
    fvm::ddt(voidfraction, U) - fvm::Sp(fvc::ddt(voidfraction), U)
  + fvm::div(phi, U) - fvm::Sp(fvc::div(phi), U)
  - fvm::laplacian(voidfraction*nu, U)
 ==
    Ksl/rho*Us - fvm::Sp(Ksl/rho, U)
  + explicitSource/rho
);

UEqn.relax();

if (piso.momentumPredictor())
{
    solve(UEqn == -voidfraction*gradp);
}

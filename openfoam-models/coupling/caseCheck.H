/*---------------------------------------------------------------------------*\
Function
    Foam::checkCase

Description
    The case check printed before the first time step (and alone with
    cfdDemPisoFoam -checkCase): mesh size, particle count and size classes,
    d/dx per class with the voidage treatment each class gets, the CFD step
    against the particle response time, the DEM step against the Rayleigh
    time, and a memory estimate. Contradictions stop the run with a message
    saying what to change: voidfraction boundary values outside (0, 1],
    voidfraction not fixedValue where fluid enters, particles outside the
    mesh (all of them: an error; some: a warning), d/dx beyond what the
    chosen voidage supports (a warning naming the better model). The DEM /
    CFD time-step check is in cfdDemCoupling's constructor.

SourceFiles
    caseCheck.C

\*---------------------------------------------------------------------------*/

#ifndef caseCheck_H
#define caseCheck_H

#include "cfdDemCoupling.H"

namespace Foam
{

//- The voidfraction boundary values in (0, 1], and fixedValue where fluid
//  enters (FatalError naming the patch); before LIGGGHTS starts
void checkVoidfractionBoundaries(const volScalarField& alpha, const volVectorField& U);

//- Print the case check; FatalError on contradictions
void checkCase
(
    const fvMesh& mesh,
    const cfdDemCoupling& coupling,
    const volScalarField& voidfraction,
    const volVectorField& U,
    const dimensionedScalar& rho,
    const dimensionedScalar& nu
);

} // End namespace Foam

#endif

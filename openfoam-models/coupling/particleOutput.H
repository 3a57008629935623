/*---------------------------------------------------------------------------*\
Class
    Foam::particleOutput

Description
    The particles as ParaView sees them: at every write time (and at the
    start, unless that time was written before) one VTK XML PolyData file
    postProcessing/cfdDemCoupling/particles/particles_<time>.vtp with, per
    particle, its tag, diameter, size class, velocity, the fluid force of
    that coupling step (all force models, N), the fluid velocity and fluid
    fraction interpolated to it, and the rank that holds it (-1: outside the
    mesh). particles.pvd beside them lists every file in the folder, so the
    series of a continued run includes the earlier one.

    Collective: every rank calls write(); the master writes.

SourceFiles
    particleOutput.C

\*---------------------------------------------------------------------------*/

#ifndef particleOutput_H
#define particleOutput_H

#include "fvMesh.H"
#include "particleSlots.H"

namespace Foam
{

class particleOutput
{
    const fvMesh& mesh_;
    const fileName dir_;

    void writeSeries() const;

public:

    explicit particleOutput(const fvMesh& mesh);

    //- True if the particles of the current time were written before
    bool written() const;

    //- Write the current time's file. fluidForce and fluidVelocity hold 3
    //  values per slot, fluidFraction one; all three are zero (or ignored)
    //  for slots this rank does not hold.
    void write
    (
        const particleSlots& slots,
        const double* fluidForce,
        const double* fluidVelocity,
        const scalarField& fluidFraction
    ) const;
};

} // End namespace Foam

#endif

/*---------------------------------------------------------------------------*\
Class
    Foam::fluidAcceleration

Description
    The fluid's material derivative Du/Dt = dU/dt + (U . grad) U on the
    cells, for the virtual-mass force, computed by the Rust library in one
    pass over the cells and one over the faces (Gauss linear face values,
    interstitial flux phi/alpha_f; rust-core/src/fields/convective_acceleration.rs).
    The mesh addressing is handed over once for a static mesh.

    dU/dt: the coupling runs at the start of a time step, when OpenFOAM has
    just copied U into U.oldTime(), so fvc::ddt(U) would be zero there.
    The rate is therefore the backward difference over the last step,
    (U - U_prev)/deltaT0, where U_prev is U at the previous coupling step.
    U_prev is written with the fields at the write times (UpreviousCoupling)
    and read back when a run continues, so a continued run sees the same
    dU/dt as the uninterrupted one; before the first step it is zero.

    Coupled patches (processor, cyclic) take the linear interpolate of the
    two cells, w U_P + (1 - w) U_N; every other patch its own face values.

SourceFiles
    fluidAcceleration.C

\*---------------------------------------------------------------------------*/

#ifndef fluidAcceleration_H
#define fluidAcceleration_H

#include "fvMesh.H"
#include "volFields.H"
#include "surfaceFields.H"
#include "coupling-shim/src/lib.rs.h"

namespace Foam
{

class fluidAcceleration
{
    const fvMesh& mesh_;

    rust::Box<coupling::ConvectiveAcceleration> model_;

    // Per-step buffers of the boundary values (non-empty patches, in patch order)
    scalarField boundaryPhi_, boundaryAlpha_;
    vectorField boundaryU_;

    //- U at the previous coupling step (written and read with the fields)
    volVectorField previousU_;

    //- False until previousU_ holds a real previous state
    bool hasPrevious_;

    volVectorField DUDt_;

public:

    explicit fluidAcceleration(const fvMesh& mesh);

    //- Du/Dt of the interstitial velocity U [m/s^2]; phi is the superficial flux.
    //  Call once per coupling step with advance = true: that moves U_prev on.
    //  The start state's call (before the first step) leaves it, so that a
    //  continued run's first step sees the U_prev it read.
    const volVectorField& compute
    (
        const volVectorField& U,
        const surfaceScalarField& phi,
        const volScalarField& voidfraction,
        bool advance
    );
};

} // End namespace Foam

#endif

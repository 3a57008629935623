/*---------------------------------------------------------------------------*\
Class
    Foam::liggghtsCoupling

Description
    LIGGGHTS 3.8.0 run in-process through its CFD-coupling library
    interface (library_cfd_coupling.h), behind a private implementation so
    that no LIGGGHTS header reaches an OpenFOAM header.

    Particle data are global arrays indexed by tag - 1 (LIGGGHTS sums each
    array over the ranks, so every rank sees every particle and a rank
    fills only the particles it owns, zero elsewhere). A slot whose radius
    is zero holds no particle (a deleted or not yet inserted tag).

    All calls are collective: every rank must make them in the same order.

SourceFiles
    liggghtsCoupling.C

\*---------------------------------------------------------------------------*/

#ifndef liggghtsCoupling_H
#define liggghtsCoupling_H

#include "fileName.H"
#include "scalar.H"
#include "label.H"
#include "List.H"
#include "Pair.H"
#include "string.H"
#include <memory>

namespace Foam
{

class liggghtsCoupling
{
    struct implementation;
    std::unique_ptr<implementation> impl_;

    void pullContactForce();

public:

    //- Start LIGGGHTS on a duplicate of MPI_COMM_WORLD and read the script
    //  (relative to the current working directory). Starts MPI if the
    //  serial OpenFOAM run did not. Each (name, value) pair becomes a
    //  command-line variable (-var name value), which the script's own
    //  'variable name index ...' line does not override. With implicitDrag
    //  the script's force fix is couple/cfd/force/implicit, which also takes
    //  the per-particle drag coefficient and fluid velocity (push()).
    //  couplingInterval (DEM steps per run()) is passed as the variable
    //  couplingInterval, the averaging window of the script's optional
    //  contactForceDem fix (contactForceMagnitude()).
    liggghtsCoupling
    (
        const fileName& script,
        const List<Pair<string>>& variables,
        bool implicitDrag,
        label couplingInterval
    );

    ~liggghtsCoupling();

    liggghtsCoupling(const liggghtsCoupling&) = delete;
    void operator=(const liggghtsCoupling&) = delete;

    //- DEM time step set by the script [s]
    scalar demTimeStep() const;

    //- Value of an equal-style variable of the script, if it has one
    bool variable(const std::string& name, scalar& value) const;

    //- Advance the DEM by nSteps steps with the forces last pushed
    void run(label nSteps);

    //- Run one LIGGGHTS input command (e.g. write_restart)
    void command(const std::string& line);

    //- Copy each particle's force and torque of the last DEM step into
    //  the per-atom store that goes into the restart file; call just
    //  before write_restart
    void saveForcesForRestart();

    //- After the start of a run read from a restart, put the stored
    //  force and torque back (LIGGGHTS' set-up recomputed them without the
    //  implicit-drag increment), so the first DEM step continues the
    //  written state exactly. False if the restart has no stored forces.
    bool restoreForcesOfRestart();

    //- Pull positions, velocities and radii (and the mean contact force
    //  when the script has the fix); resizes the arrays when the
    //  highest tag changed. Returns the number of slots (highest tag).
    label pull();

    //- Number of slots of the arrays (highest tag at the last pull)
    label nSlots() const;

    //- Contiguous x0 y0 z0 x1 ... [m], nSlots()*3 values
    const double* positions() const;
    //- [m/s]
    const double* velocities() const;
    //- [m], zero for an empty slot
    const double* radii() const;

    //- Whether the script has the contactForceDem fix (and its windows
    //  end on the coupling steps)
    bool hasContactForce() const;

    //- With hasContactForce(): mean over the DEM steps of the last run()
    //  of |contact force| (pair + wall) per slot [N], nSlots() values, zero
    //  for an empty slot
    const double* contactForceMagnitude() const;

    //- Fluid force per slot [N], nSlots()*3 values, filled by the caller;
    //  with implicitDrag the force less the drag
    double* force();

    //- Drag coefficient per slot [kg/s] (implicitDrag), nSlots() values
    double* dragCoefficient();

    //- Fluid velocity at each slot [m/s], nSlots()*3 values
    double* fluidVelocity();

    //- The reverse of push(): read back the arrays LIGGGHTS holds
    //  (dragforce, and with implicitDrag Ksl and uf; after a restart, those
    //  of the restart file) into force(), dragCoefficient() and
    //  fluidVelocity(); Ksl zero without implicitDrag
    void pullPushedArrays();

    //- Hand the force array to the DEM (zero torque alongside), and with
    //  implicitDrag the drag coefficients and fluid velocities: written
    //  into the couple/cfd fixes' per-atom arrays of this rank's atoms;
    //  the rows of particles hosted by this rank's fluid cells but held by
    //  another rank's DEM go to the other ranks (collective)
    void push();
};

} // End namespace Foam

#endif

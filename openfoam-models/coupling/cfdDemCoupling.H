/*---------------------------------------------------------------------------*\
Class
    Foam::cfdDemCoupling

Description
    One coupling step between the fluid and LIGGGHTS, in stages: DEM run,
    locate, voidage, interpolation + forces, exchange fields. Reads
    constant/couplingProperties:

    \table
        Property          | Description                        | Required | Default
        couplingInterval  | DEM steps per CFD step             | yes      |
        demScript         | LIGGGHTS script, relative to CFD/  | yes      |
        voidFractionModel | centre                             | yes      |
        interpolationModel| cellValue                          | yes      |
        forceModels       | list of force models               | yes      |
        voidfractionRate  | solidFlux, timeDerivative or none  | no       | solidFlux
        diagnostics       | see couplingDiagnostics            | no       | off
    \endtable

    voidfractionRate sets the d(alpha_f)/dt source of the pressure
    equation. timeDerivative differentiates the voidage field in time; with
    the centroid method a particle crossing a face changes two cells'
    voidage in one step, and that spike drives the pressure (the force
    oscillations CFDEM users know). solidFlux uses the particle continuity
    equation instead, d(alpha_f)/dt = div(alpha_s Us), which is smooth;
    none drops the term (a fixed bed).

    A run started from a later time than 0 (startFrom latestTime) hands
    LIGGGHTS the restart written at that time: the DEM script gets the
    variable restartFile (-var restartFile ../DEM/restart/liggghts.restart.<time>),
    so it should read 'variable restartFile index <first bed>' and
    'read_restart ${restartFile}'.

    The CFD time step must equal couplingInterval DEM time steps; the run
    is refused before its first step otherwise. Each step appends a row to
    postProcessing/cfdDemCoupling/<startTime>/coupling.csv.

SourceFiles
    cfdDemCoupling.C

\*---------------------------------------------------------------------------*/

#ifndef cfdDemCoupling_H
#define cfdDemCoupling_H

#include "fvMesh.H"
#include "volFields.H"
#include "surfaceFields.H"
#include "IOdictionary.H"
#include "boundBox.H"
#include "meshSearch.H"
#include "OFstream.H"
#include "particleSlots.H"
#include "liggghtsCoupling.H"
#include "voidFractionModel.H"
#include "interpolationModel.H"
#include "forceModel.H"
#include "couplingDiagnostics.H"
#include "particleOutput.H"
#include "fluidAcceleration.H"

namespace Foam
{

class cfdDemCoupling
{
public:

    //- Wall time of the last coupling step per stage [s]
    struct stageTimes
    {
        scalar dem = 0, locate = 0, voidage = 0, forces = 0, fluid = 0;
        //- Parts of forces: interpolation (with the grad p and Du/Dt fields), the exchange
        //  fields (with smoothExchange and the momentum balance), and the diagnostics,
        //  particle files, implicit-drag split and push; the rest is the force models
        scalar interpolate = 0, exchange = 0, diagnostics = 0;
    };

private:

    const fvMesh& mesh_;
    IOdictionary dict_;
    const label couplingInterval_;

    enum class rateForm { solidFlux, timeDerivative, none };
    const rateForm rateForm_;

    // The models come before LIGGGHTS: a bad dictionary is refused before the DEM starts.
    autoPtr<voidFractionModel> voidage_;
    autoPtr<interpolationModel> interpolation_;
    rust::Box<coupling::ForceSet> forces_;
    PtrList<forceModel> forceModels_;
    coupling::ForceNeeds needs_;
public:

    //- particleDrag: how the DEM applies the drag between coupling steps
    enum class particleDragForm { explicitForce, implicitParticle, implicitMixture };

private:

    const particleDragForm particleDrag_;
    liggghtsCoupling dem_;

    // Per-slot scratch, resized only when the slot count changes
    labelList cells_;
    scalarField particleVoidfraction_;
    vectorField pressureGradient_, fluidAcceleration_;
    vectorField explicitSourceField_;

    //- Du/Dt on the cells, when a force model reads it (virtualMass)
    autoPtr<fluidAcceleration> DUDt_;

    // Last step's totals
    label nParticles_ = 0;
    label nLost_ = 0;
    label nLostTotal_ = 0;
    voidageTotals voidTotals_;
    coupling::ForceSummary forceTotals_;
    vector fluidMomentum_ = Zero;
    stageTimes times_;

    autoPtr<OFstream> csv_;
    const word startTimeName_;

    //- This rank's mesh bounding box (slightly inflated), to skip searches for off-rank points
    boundBox localBounds_;

    //- Octree search of the host cell of a particle that left its cell's neighbourhood
    meshSearch search_;

    //- The paper's diagnostics, when couplingProperties has a diagnostics dictionary
    autoPtr<couplingDiagnostics> diagnostics_;

    //- Particle files for ParaView at the write times
    particleOutput particles_;

    //- Fluid force and velocity of the start state, until writeStartParticles()
    vectorField startForce_, startFluidVelocity_;

    void resize(label nSlots);
    void locate(const particleSlots& slots);
    label findHostCell(const point& p, label previous) const;
    void writeRow();
    //- The step's force, momentum and voidage totals summed (the peak: maxed) over the ranks
    void sumOverRanks();

public:

    cfdDemCoupling
    (
        const fvMesh& mesh,
        const dimensionedScalar& rho,
        const dimensionedScalar& nu
    );

    //- Advance the DEM one CFD step (unless advanceDem is false: the
    //  first call, before the time loop, only computes the forces of the
    //  start state) and update the coupling fields. gradp is grad p of the
    //  step's start, which the solver's momentum predictor reads as well
    //  (computed once per step; read only by the pressureGradient force).
    void evolve
    (
        volScalarField& voidfraction,
        const volVectorField& U,
        const volVectorField& gradp,
        const surfaceScalarField& phi,
        volVectorField& Us,
        volScalarField& Ksl,
        volVectorField& explicitSource,
        bool advanceDem = true
    );

    //- Particle file of the start state, unless that time's was written
    //  before (call after the case check, so that -checkCase writes nothing)
    void writeStartParticles();

    //- Log the step (one row of coupling.csv) with the fluid solve's wall time [s]
    void finishStep(scalar fluidWallTime);

    //- d(alpha_f)/dt for the pressure equation [1/s] (voidfractionRate)
    tmp<volScalarField> voidfractionRate
    (
        const volScalarField& voidfraction,
        const volVectorField& Us
    ) const;

    //- Write the DEM restart beside the CFD time folder
    void writeRestart();

    label nParticles() const { return nParticles_; }
    label couplingInterval() const { return couplingInterval_; }
    //- True unless particleDrag explicit: the DEM re-evaluates the drag every DEM step
    bool implicitDrag() const { return particleDrag_ != particleDragForm::explicitForce; }
    particleDragForm particleDrag() const { return particleDrag_; }
    const dictionary& dict() const { return dict_; }
    const liggghtsCoupling& dem() const { return dem_; }
    const voidFractionModel& voidage() const { return *voidage_; }

    //- The particle slots of the last step (host cells on this rank)
    particleSlots slots() const;
    label nLost() const { return nLostTotal_; }
    const stageTimes& times() const { return times_; }
};

} // End namespace Foam

#endif

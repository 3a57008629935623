/*---------------------------------------------------------------------------*\
Class
    Foam::couplingDiagnostics

Description
    The paper's diagnostics (eq 21-23) per particle size class, computed in
    Rust each coupling step and written by the master rank:

    - postProcessing/cfdDemCoupling/<startTime>/diagnostics.csv, one row per step:
      time, then per class k and for all particles: n_k, sigmaPf_k (mean
      |fluid force less hydrostatic buoyancy| / mean buoyant weight),
      sigmaCol_k (mean |contact force| / mean buoyant weight; 0 at the
      first step), wAxial_k (mean velocity along the axis, m/s), front_k
      and rear_k (max / min position along the axis, m), and when the DEM
      script has the contactForceDem fix (liggghts-case/coupling.lmp, defined
      unless demStepContactForce is no) sigmaColDem_k (as sigmaCol_k, with
      |contact force| sampled every contactForceSampleInterval DEM steps
      and averaged over the CFD step);
    - postProcessing/cfdDemCoupling/profiles/<time>.csv at profileTimes:
      z, solidFractionAxis, solidFractionSection, solidFraction_<k>.

    The axis is against gravity, through axisPoint.

Usage
    \verbatim
    diagnostics
    {
        classDiameters   (0.005 0.010); // m, nearest diameter gives the class
        particleDensity  2000;          // kg/m^3
        profileTimes     (0.5 1);       // s (optional)
        profileBinWidth  0.01;          // m
        axisRadius       0.01;          // m
        axisPoint        (0 0 0);       // m (optional)
        demStepContactForce yes;        // sigmaColDem columns (optional)
        contactForceSampleInterval 1;   // DEM steps between its samples; divides
                                        // couplingInterval (optional)
    }
    \endverbatim

SourceFiles
    couplingDiagnostics.C

\*---------------------------------------------------------------------------*/

#ifndef couplingDiagnostics_H
#define couplingDiagnostics_H

#include "fvMesh.H"
#include "volFields.H"
#include "OFstream.H"
#include "particleSlots.H"
#include "coupling-shim/src/diagnostics_bridge.rs.h"

namespace Foam
{

class couplingDiagnostics
{
    const fvMesh& mesh_;
    const dictionary dict_;
    //- Whether the DEM exports the per-step contact force (sigmaColDem)
    const bool demContactForce_;
    rust::Box<coupling::Diagnostics> diagnostics_;
    scalarList profileTimes_;
    label nextProfile_ = 0;
    scalarField classSums_;
    //- Every particle's fluid force of this step, summed over the ranks
    //  (parallel only)
    scalarList allFluidForce_;
    scalarField profileSums_;
    autoPtr<OFstream> csv_;
    const word startTimeName_;

    void writeProfile(const particleSlots& slots, const volScalarField& voidfraction);
    void openLog();

public:

    //- The keywords of the diagnostics dictionary
    static wordList keywords()
    {
        return
        {
            "classDiameters", "particleDensity", "profileTimes", "profileBinWidth",
            "axisRadius", "axisPoint", "demStepContactForce", "contactForceSampleInterval"
        };
    }

    couplingDiagnostics
    (
        const fvMesh& mesh,
        const dictionary& dict,
        scalar fluidDensity,
        bool demContactForce
    );

    //- Check every keyword and value of dict (FatalIOError naming them), as
    //  the constructor reads them; called before LIGGGHTS starts
    static void check(const fvMesh& mesh, const dictionary& dict, scalar fluidDensity);

    //- One coupling step: the forces just computed (3 per slot, N), the
    //  DEM's mean |contact force| over the step (1 per slot, N; empty when
    //  not exported); log false for the start state (it only primes the
    //  contact-force state)
    void update
    (
        const particleSlots& slots,
        rust::Slice<const double> fluidForce,
        rust::Slice<const double> demContactForce,
        const volScalarField& voidfraction,
        bool log
    );
};

} // End namespace Foam

#endif

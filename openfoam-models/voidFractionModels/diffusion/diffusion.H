/*---------------------------------------------------------------------------*\
Class
    Foam::voidFractionModels::diffusion

Description
    Diffusion voidage of Zhang et al. (2023), eq 13-15 ("virtual mass
    distribution function"): start from the particle centroid (PCM) solid
    fraction and diffuse it in pseudo-time tau,

        d alpha_p / d tau = laplacian(Gamma alpha_p)      (form paper)
                          = div(Gamma grad alpha_p)       (form conservative)

    up to tau = b^2/4 with b = bandwidth * d: for Gamma = 1 this spreads each
    particle's volume with the heat kernel (4 pi tau)^-3/2 exp(-r^2/(4 tau)),
    a Gaussian of standard deviation b/sqrt(2) per direction. Gamma = 1
    around the particles with d/h >= sizeRatioThreshold (h = V^(1/3) of the
    host cell), 0.001 elsewhere; with no such particle the diffusion is
    skipped and the result is exactly PCM at PCM cost.

    The forms differ where Gamma jumps (the edge of a coarse region): paper,
    as printed, drives Gamma*alpha_p towards uniform, so solid piles up on
    the Gamma = 0.001 side (steady ratio 1000 across the jump; a uniform
    field does not stay uniform); conservative keeps a uniform field uniform
    (harmonic-mean Gamma on the faces). perClass diffuses each coarse size
    class with its own bandwidth b*d_class (conservative operator) and keeps
    the fine classes as PCM, then sums: fines are not smeared by the coarse
    kernel. One size only: perClass = conservative. (Rust tests
    paper_and_conservative_differ_at_gamma_jump, uniform_field_stays_uniform,
    per_class_is_sum_of_fine_pcm_and_coarse_diffusion.)

    bandwidth is in particle diameters: the default 1.5 is the smallest of
    those benchmarked that keeps alpha_p <= 0.74 at solid fraction 0.5 for
    d/h = 1..3 (docs/voidage-accuracy.md). The explicit sub-steps needed grow
    as about 1.7 (b d/h)^2 (15 at d/h = 2, 34 at d/h = 3).

    The pseudo-time integration is explicit (stable step 0.9 V/sum(Gamma_f
    |S_f|/|d_PN|), at least diffusionSteps sub-steps) over the internal
    faces; boundary faces carry no flux, so the particle volume is
    conserved to round-off. On a decomposed mesh the processor faces carry
    flux too: one halo exchange per sub-step (one non-blocking message per
    processor patch carrying every field being diffused) and global reductions of the bandwidth, the Gamma
    regions and the stable step make -np N give the serial field to
    round-off. Cyclic patches carry no flux (in serial and parallel alike).

    The mesh topology (owner, neighbour, |S_f|/|d_PN| of the internal and
    processor faces, V, V^(1/3)) is handed to the Rust model once; a moving
    or changing mesh is not supported.

    smoothExchange yes applies the same diffusion to Ksl and Ksl*Us (the
    semi-implicit exchange fields), conserving their volume integrals; the
    coupling must call smoothExchange(Ksl, Us) after filling them.

Usage
    \verbatim
    voidFractionModel diffusion;
    diffusionProps
    {
        alphaMin            0.3;    // lower bound of alpha_f, (0, 1); required
        bandwidth           1.5;    // b/d, (0, inf); default 1.5
        sizeRatioThreshold  0.2;    // d/h from which Gamma = 1, (0, 10]; default 0.2
        diffusionSteps      1;      // minimum explicit sub-steps, [1, 10000]; default 1
        form                conservative; // paper | conservative | perClass; default conservative
        smoothExchange      yes;    // also smooth Ksl, Us; default yes
    }
    \endverbatim

    Any other keyword in diffusionProps is refused (FatalIOError), as is an
    out-of-range value (the message names the dictionary, keyword, value and
    valid range).

SourceFiles
    diffusion.C

\*---------------------------------------------------------------------------*/

#ifndef voidFractionModels_diffusion_H
#define voidFractionModels_diffusion_H

#include "voidFractionModel.H"
#include "haloExchange.h"

namespace Foam
{
namespace voidFractionModels
{

//- Halo exchange over the processor patches of a mesh for the Rust side
class foamHaloExchange
:
    public coupling::HaloExchange
{
    const fvMesh& mesh_;

    //- Processor patches, in the order of the processor faces
    labelList patches_;

    //- Number of faces on those patches
    label nFaces_;

    //- Per-patch message buffers of the exchange (all fields of a patch together)
    List<scalar> sendBuffer_;
    List<scalar> receiveBuffer_;

    //- Scratch for reduce_max_in_place
    List<scalar> list_;

public:

    explicit foamHaloExchange(const fvMesh& mesh);

    //- Processor patches carrying diffusion flux
    const labelList& patches() const { return patches_; }

    void exchange(rust::Slice<const double> local, rust::Slice<double> remote) override;
    double reduce_max(double x) override;
    double reduce_min(double x) override;
    void reduce_max_in_place(rust::Slice<double> values) override;
};


class diffusion
:
    public voidFractionModel
{
    foamHaloExchange halo_;
    rust::Box<coupling::Voidage> model_;
    const bool smoothExchange_;
    //- Sub-steps last written to the log (-1: none yet): the count is logged when it changes,
    //  as it sets the cost of the model.
    label loggedSubsteps_;

public:

    TypeName("diffusion");

    diffusion(const dictionary& couplingDict, const fvMesh& mesh);

    voidageTotals compute
    (
        const particleSlots& particles,
        volScalarField& voidfraction,
        scalarField& particleVoidfraction
    ) override;

    void smoothExchange(volScalarField& Ksl, volVectorField& Us) override;
};

} // End namespace voidFractionModels
} // End namespace Foam

#endif

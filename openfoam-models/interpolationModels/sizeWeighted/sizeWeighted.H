/*---------------------------------------------------------------------------*\
Class
    Foam::interpolationModels::sizeWeighted

Description
    Size-weighted interpolation of Zhang et al. (2023), eq 16-17: the cells
    whose centres lie inside the particle sphere, |x_p - x_i| <= r_p, get
    the weights w_i = (1/|x_p - x_i|) / sum_j (1/|x_p - x_j|) and
    u(x_p) = sum_i w_i u_i. A particle smaller than the cells (no centre
    inside) takes its host-cell value; a centre within 1e-12 r_p of x_p is
    taken alone (no 1/0). The cell centres are indexed once per mesh
    (uniform bucket grid, Rust CellCentreIndex).

    Parallel: every rank sums over its own cell centres inside every
    particle's sphere (particles whose sphere misses the rank's bounding box
    cost one box test); each rank then sends the sums of the slots it does
    not host but reaches (near a processor boundary) to the others, for all
    the fields of a step at once, and the host rank adds them and divides.
    Centres on the other side of a processor boundary are so included
    exactly: -np N gives the serial values to round-off. Serial runs take
    the one-pass form (no partial sums stored).

Usage
    \verbatim
    interpolationModel sizeWeighted;
    \endverbatim

SourceFiles
    sizeWeighted.C

\*---------------------------------------------------------------------------*/

#ifndef interpolationModels_sizeWeighted_H
#define interpolationModels_sizeWeighted_H

#include "interpolationModel.H"

namespace Foam
{
namespace interpolationModels
{

class sizeWeighted
:
    public interpolationModel
{
    rust::Box<coupling::SizeWeightedInterpolation> model_;

    //- Partial sums, size_weighted_partial_width() per slot
    scalarField partial_;

    //- Adds to partial_ (rowWidth values per slot) the other ranks' sums
    //  of the slots hosted here. Collective.
    void addOtherRanksSums(const particleSlots& particles, label rowWidth);

public:

    TypeName("sizeWeighted");

    sizeWeighted(const dictionary& couplingDict, const fvMesh& mesh);

    void interpolate
    (
        const volVectorField& field,
        const particleSlots& particles,
        rust::Slice<double> out
    ) override;

    //- Up to three fields in one search and one sum over the ranks (more:
    //  in groups of three)
    void interpolate
    (
        const UPtrList<const volVectorField>& fields,
        const particleSlots& particles,
        const UList<particleVectors>& outs
    ) override;
};

} // End namespace interpolationModels
} // End namespace Foam

#endif

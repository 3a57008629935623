/*---------------------------------------------------------------------------*\
Class
    Foam::voidFractionModels::divided

Description
    Divided voidage (the CFDEM-style reference): each particle's volume is
    split into 29 equal parts at satellite points inside the sphere (the
    centre, and 14 points on each of two shells at 0.651 r and 0.911 r that
    halve the volume of their equal-volume shells), and each part goes to
    the cell that holds its point. It spreads a particle over the cells it
    covers without any smoothing length, so it follows the particle shape
    but, for d/h >= 1, a single cell may still receive a large share.

    The satellite points are located with the mesh: a walk from last step's
    cell of the point (or the particle's host cell) across the face whose
    plane the point lies beyond, until the point is inside all face planes
    (exact for convex cells), or the octree (findCell CELL_TETS) when there
    is no start cell. A walk that leaves through a wall, inlet or outlet
    face means the point is not in the mesh (for a non-convex mesh portion
    this can miss a cell; the share then goes to the host cell); one that
    reaches a processor face asks the octree (a rank's part of the mesh
    need not be convex), if the point lies in the rank's bounding box. A point that lies in no
    cell (a particle overlapping a wall) gives its share to the host cell:
    the volume is conserved. On a decomposed mesh every rank deposits the
    shares of all particles whose points lie in its cells (particles near
    the processor boundary included); the number of points found per
    particle is summed over the ranks and the host rank adds the missing
    shares to the host cell, so -np N gives the serial field.

Usage
    \verbatim
    voidFractionModel divided;
    dividedProps
    {
        alphaMin    0.3;    // lower bound of the fluid fraction, (0, 1)
    }
    \endverbatim

SourceFiles
    divided.C

\*---------------------------------------------------------------------------*/

#ifndef voidFractionModels_divided_H
#define voidFractionModels_divided_H

#include "voidFractionModel.H"
#include "boundBox.H"

namespace Foam
{
namespace voidFractionModels
{

class divided
:
    public voidFractionModel
{
    rust::Box<coupling::Voidage> model_;

    //- Satellite offsets in particle radii
    List<vector> offsets_;

    //- Local mesh bounds
    const boundBox bounds_;

    //- Cell of every satellite point (29 per slot, -1: not in this mesh)
    labelList satelliteCells_;

    //- Points found per slot, summed over the ranks (parallel only)
    labelList found_;

    //- Most cells a point walk may cross before falling back to the octree
    static constexpr label maxWalk = 64;

    //- What walk returns when it reaches a processor face
    static constexpr label leftThroughProcessorFace = -2;

    //- Walk from celli towards p across the faces p lies beyond; -1 when
    //  the walk leaves the mesh through a boundary face,
    //  leftThroughProcessorFace when it reaches a processor face
    label walk(const point& p, label celli) const;

    //- Cell of p: walk from last step's cell (or the host cell), or the
    //  cell-tet octree when there is neither and p is in this rank's box
    label locatePoint(const point& p, label cached, label host) const;

public:

    TypeName("divided");

    divided(const dictionary& couplingDict, const fvMesh& mesh);

    //- The satellite offsets in particle radii, from the Rust library (the
    //  definition the model deposits with; also read by voidageAccuracyFoam)
    static List<vector> satelliteOffsets();

    voidageTotals compute
    (
        const particleSlots& particles,
        volScalarField& voidfraction,
        scalarField& particleVoidfraction
    ) override;
};

} // End namespace voidFractionModels
} // End namespace Foam

#endif

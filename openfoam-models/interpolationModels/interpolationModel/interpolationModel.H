/*---------------------------------------------------------------------------*\
Class
    Foam::interpolationModel

Description
    Run-time selectable Euler-to-Lagrange interpolation of fluid fields to
    the particles, chosen by the keyword interpolationModel in
    constant/couplingProperties.

SourceFiles
    interpolationModel.C

\*---------------------------------------------------------------------------*/

#ifndef interpolationModel_H
#define interpolationModel_H

#include "fvMesh.H"
#include "volFields.H"
#include "dictionary.H"
#include "runTimeSelectionTables.H"
#include "particleSlots.H"

namespace Foam
{

//- Where an interpolated vector field goes: 3 values per particle slot (a
//  rust::Slice<double> cannot be assigned, so lists hold these instead)
struct particleVectors
{
    double* data = nullptr;
    size_t size = 0;

    rust::Slice<double> slice() const { return {data, size}; }
};


class interpolationModel
{
protected:

    const fvMesh& mesh_;

public:

    TypeName("interpolationModel");

    declareRunTimeSelectionTable
    (
        autoPtr,
        interpolationModel,
        dictionary,
        (const dictionary& couplingDict, const fvMesh& mesh),
        (couplingDict, mesh)
    );

    interpolationModel(const fvMesh& mesh);

    virtual ~interpolationModel() = default;

    static autoPtr<interpolationModel> New
    (
        const dictionary& couplingDict,
        const fvMesh& mesh
    );

    //- Value of a cell vector field at every particle slot (3 per slot;
    //  zero for slots not on this rank)
    virtual void interpolate
    (
        const volVectorField& field,
        const particleSlots& particles,
        rust::Slice<double> out
    ) = 0;

    //- The vector fields of one coupling step at once, fields[i] into
    //  outs[i]. The default takes them one by one; a model that searches
    //  per particle (sizeWeighted) searches once and, on a decomposed mesh,
    //  sums over the ranks once.
    virtual void interpolate
    (
        const UPtrList<const volVectorField>& fields,
        const particleSlots& particles,
        const UList<particleVectors>& outs
    );
};

} // End namespace Foam

#endif

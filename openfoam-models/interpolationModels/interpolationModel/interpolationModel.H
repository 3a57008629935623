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
};

} // End namespace Foam

#endif

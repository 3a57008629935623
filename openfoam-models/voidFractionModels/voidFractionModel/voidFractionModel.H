/*---------------------------------------------------------------------------*\
Class
    Foam::voidFractionModel

Description
    Run-time selectable voidage (fluid fraction) model, chosen by the
    keyword voidFractionModel in constant/couplingProperties and set up from
    its <name>Props sub-dictionary. The physics lives in the Rust library;
    a model here reads and checks its keywords and hands the mesh and
    particle data over as slices.

    Models: centre (PCM), diffusion (paper eq 13-15), divided (satellite
    points). smoothExchange(Ksl, Us) is a hook for models that also smooth
    the momentum-exchange fields (diffusion); the others leave them as they
    are.

SourceFiles
    voidFractionModel.C

\*---------------------------------------------------------------------------*/

#ifndef voidFractionModel_H
#define voidFractionModel_H

#include "fvMesh.H"
#include "volFields.H"
#include "dictionary.H"
#include "runTimeSelectionTables.H"
#include "particleSlots.H"

namespace Foam
{

class voidFractionModel
{
protected:

    const fvMesh& mesh_;

public:

    TypeName("voidFractionModel");

    declareRunTimeSelectionTable
    (
        autoPtr,
        voidFractionModel,
        dictionary,
        (const dictionary& couplingDict, const fvMesh& mesh),
        (couplingDict, mesh)
    );

    voidFractionModel(const fvMesh& mesh);

    virtual ~voidFractionModel() = default;

    //- Select from couplingProperties (keyword voidFractionModel)
    static autoPtr<voidFractionModel> New
    (
        const dictionary& couplingDict,
        const fvMesh& mesh
    );

    //- Fill the fluid fraction of every cell and at every particle
    virtual voidageTotals compute
    (
        const particleSlots& particles,
        volScalarField& voidfraction,
        scalarField& particleVoidfraction
    ) = 0;

    //- Smooth the implicit exchange fields like the voidage (diffusion with
    //  smoothExchange yes), conserving sum(V Ksl) and sum(V Ksl Us). Call it
    //  once per coupling step after Ksl and Us are filled, on every rank.
    //  It sets the cell values; the caller makes the boundary values.
    //  Default: nothing.
    virtual void smoothExchange(volScalarField& Ksl, volVectorField& Us)
    {}
};

} // End namespace Foam

#endif

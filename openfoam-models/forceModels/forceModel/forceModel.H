/*---------------------------------------------------------------------------*\
Class
    Foam::forceModel

Description
    Run-time selectable fluid force on the particles, listed in
    forceModels (...) in constant/couplingProperties. Each model reads its
    <name>Props sub-dictionary (where it has one) and adds the matching
    Rust force model to the force set, which evaluates them all at once.

SourceFiles
    forceModel.C

\*---------------------------------------------------------------------------*/

#ifndef forceModel_H
#define forceModel_H

#include "fvMesh.H"
#include "dictionary.H"
#include "runTimeSelectionTables.H"
#include "PtrList.H"
#include "coupling-shim/src/lib.rs.h"

namespace Foam
{

class forceModel
{
public:

    TypeName("forceModel");

    declareRunTimeSelectionTable
    (
        autoPtr,
        forceModel,
        dictionary,
        (const dictionary& couplingDict, const fvMesh& mesh, coupling::ForceSet& forces),
        (couplingDict, mesh, forces)
    );

    forceModel() = default;

    virtual ~forceModel() = default;

    static autoPtr<forceModel> New
    (
        const word& modelType,
        const dictionary& couplingDict,
        const fvMesh& mesh,
        coupling::ForceSet& forces
    );

    //- All models named in couplingProperties forceModels (...)
    static PtrList<forceModel> NewList
    (
        const dictionary& couplingDict,
        const fvMesh& mesh,
        coupling::ForceSet& forces
    );
};

} // End namespace Foam

#endif

#include "fluidAcceleration.H"
#include "emptyFvPatch.H"
#include "particleSlots.H"
#include "modelSelection.H"

namespace
{
    // Boundary faces the convective flux crosses: empty patches (2-D cases) carry none.
    bool hasFaceFlux(const Foam::fvPatch& patch)
    {
        return !Foam::isA<Foam::emptyFvPatch>(patch);
    }

    // Internal and boundary-face addressing with the owner weights of linear interpolation.
    rust::Box<coupling::ConvectiveAcceleration> newModel(const Foam::fvMesh& mesh)
    {
        using namespace Foam;
        DynamicList<label> cells;
        DynamicList<scalar> weights;
        for (const fvPatch& patch : mesh.boundary())
        {
            if (!hasFaceFlux(patch)) continue;
            cells.append(patch.faceCells());
            if (patch.coupled())
            {
                weights.append(patch.weights());
            }
            else
            {
                weights.append(scalarField(patch.size(), 0));
            }
        }
        return checkedStep("fluid acceleration set-up", [&]
        {
            return coupling::new_convective_acceleration
            (
                {mesh.owner().cdata(), size_t(mesh.owner().size())},
                {mesh.neighbour().cdata(), size_t(mesh.neighbour().size())},
                flat(mesh.weights().primitiveField()),
                {cells.cdata(), size_t(cells.size())}, flat(scalarField(weights)),
                flat(mesh.V().field())
            );
        });
    }

    Foam::label nFluxFaces(const Foam::fvMesh& mesh)
    {
        Foam::label n = 0;
        for (const Foam::fvPatch& patch : mesh.boundary())
        {
            if (hasFaceFlux(patch)) n += patch.size();
        }
        return n;
    }
}


Foam::fluidAcceleration::fluidAcceleration(const fvMesh& mesh)
:
    mesh_(mesh),
    model_(newModel(mesh)),
    boundaryPhi_(nFluxFaces(mesh)),
    boundaryAlpha_(boundaryPhi_.size()),
    boundaryU_(boundaryPhi_.size()),
    previousU_
    (
        IOobject
        (
            "UpreviousCoupling",
            mesh.time().timeName(),
            mesh,
            IOobject::READ_IF_PRESENT,
            IOobject::AUTO_WRITE
        ),
        mesh,
        dimensionedVector("zero", dimVelocity, Zero)
    ),
    hasPrevious_(previousU_.headerOk()),
    DUDt_
    (
        IOobject
        (
            "fluidAcceleration",
            mesh.time().timeName(),
            mesh,
            IOobject::NO_READ,
            IOobject::NO_WRITE,
            false
        ),
        mesh,
        dimensionedVector("zero", dimVelocity/dimTime, Zero)
    )
{
    if (hasPrevious_)
    {
        Info<< "fluidAcceleration: dU/dt of the first step from UpreviousCoupling" << nl;
    }
}


const Foam::volVectorField& Foam::fluidAcceleration::compute
(
    const volVectorField& U,
    const surfaceScalarField& phi,
    const volScalarField& voidfraction,
    bool advance
)
{
    // Patch values; on a coupled patch the neighbour cell's value (the weight blends it).
    label i = 0;
    forAll(mesh_.boundary(), patchi)
    {
        if (!hasFaceFlux(mesh_.boundary()[patchi])) continue;
        const fvPatchVectorField& Ub = U.boundaryField()[patchi];
        const fvPatchScalarField& alphab = voidfraction.boundaryField()[patchi];
        const fvsPatchScalarField& phib = phi.boundaryField()[patchi];
        // A plain patch's own values are referenced, not copied.
        const tmp<vectorField> UNeighbour
        (
            Ub.coupled() ? Ub.patchNeighbourField() : tmp<vectorField>(Ub)
        );
        const tmp<scalarField> alphaNeighbour
        (
            alphab.coupled() ? alphab.patchNeighbourField() : tmp<scalarField>(alphab)
        );
        forAll(phib, k)
        {
            boundaryPhi_[i] = phib[k];
            boundaryAlpha_[i] = alphaNeighbour()[k];
            boundaryU_[i] = UNeighbour()[k];
            ++i;
        }
    }

    // Before the first step, U_prev = U: no rate.
    const vectorField& previous = hasPrevious_ ? previousU_.primitiveField() : U.primitiveField();
    checkedStep("fluid acceleration", [&]
    {
        model_->compute
        (
            flat(phi.primitiveField()), flat(boundaryPhi_),
            flat(voidfraction.primitiveField()), flat(boundaryAlpha_),
            flat(U.primitiveField()), flat(boundaryU_),
            flat(previous), 1/mesh_.time().deltaT0Value(),
            flatMutable(DUDt_.primitiveFieldRef())
        );
    });
    if (advance)
    {
        previousU_.primitiveFieldRef() = U.primitiveField();
        hasPrevious_ = true;
    }
    return DUDt_;
}

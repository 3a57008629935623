#include "diffusion.H"
#include "modelSelection.H"
#include "addToRunTimeSelectionTable.H"
#include "surfaceFields.H"
#include "processorFvPatch.H"
#include "processorCyclicFvPatch.H"
#include "UIPstream.H"
#include "UOPstream.H"
#include "Pstream.H"
#include "ops.H"

namespace Foam
{
namespace voidFractionModels
{
    defineTypeNameAndDebug(diffusion, 0);
    addToRunTimeSelectionTable(voidFractionModel, diffusion, dictionary);
}
}


namespace
{
    using namespace Foam;

    //- Default kernel bandwidth b/d (docs/voidage-accuracy.md, docs/models.md): on random
    //  packings at solid fraction 0.5 it keeps alpha_p <= 0.74 for every d/h in [1, 3] with a
    //  margin (peak 0.664; b = 1.25 peaks at 0.733, b = 1 at 0.878), and it cuts PCM's RMS
    //  deviation from the nominal fraction at d/h = 2 by a factor of 20 or more.
    const scalar defaultBandwidth = 1.5;

    bool isDiffusionPatch(const fvPatch& p)
    {
        return isA<processorFvPatch>(p) && !isA<processorCyclicFvPatch>(p);
    }

    rust::Box<coupling::Voidage> makeDiffusion
    (
        const dictionary& props,
        const fvMesh& mesh,
        const labelList& procPatches
    )
    {
        checkKeywords
        (
            props,
            {"alphaMin", "bandwidth", "sizeRatioThreshold", "diffusionSteps", "form", "smoothExchange"}
        );
        const scalar alphaMin = requiredScalar(props, "alphaMin", "(0, 1)");
        const scalar bandwidth = props.getOrDefault<scalar>("bandwidth", defaultBandwidth);
        const scalar threshold = props.getOrDefault<scalar>("sizeRatioThreshold", 0.2);
        const label steps = props.getOrDefault<label>("diffusionSteps", 1);
        const word form = props.getOrDefault<word>("form", "conservative");
        const wordList forms{"paper", "conservative", "perClass"};
        if (!forms.found(form))
        {
            unknownModel(props, "form", form, forms);
        }

        // Internal faces: |S_f|/|d_PN| (deltaCoeffs = 1/|d_PN|).
        const scalarField coeff
        (
            mesh.magSf().primitiveField()*mesh.deltaCoeffs().primitiveField()
        );
        const scalarField size(pow(mesh.V().field(), 1.0/3.0));

        // Processor faces in patch order; coupled deltaCoeffs are 1/|cell-to-cell|.
        label nProc = 0;
        for (const label patchi : procPatches) nProc += mesh.boundary()[patchi].size();
        labelList procCells(nProc);
        scalarField procCoeff(nProc);
        label i = 0;
        for (const label patchi : procPatches)
        {
            const fvPatch& p = mesh.boundary()[patchi];
            const labelUList& fc = p.faceCells();
            const scalarField pc(p.magSf()*p.deltaCoeffs());
            forAll(fc, k)
            {
                procCells[i] = fc[k];
                procCoeff[i] = pc[k];
                ++i;
            }
        }

        return checkedSetup(props, [&]
        {
            return coupling::new_diffusion_voidage
            (
                alphaMin, bandwidth, threshold, steps, form,
                {mesh.owner().cdata(), size_t(mesh.owner().size())},
                {mesh.neighbour().cdata(), size_t(mesh.neighbour().size())},
                flat(coeff), flat(mesh.V().field()), flat(size),
                {procCells.cdata(), size_t(procCells.size())}, flat(procCoeff)
            );
        });
    }

    labelList diffusionPatches(const fvMesh& mesh)
    {
        DynamicList<label> patches;
        forAll(mesh.boundary(), patchi)
        {
            if (isDiffusionPatch(mesh.boundary()[patchi])) patches.append(patchi);
        }
        return labelList(std::move(patches));
    }
}


Foam::voidFractionModels::foamHaloExchange::foamHaloExchange(const fvMesh& mesh)
:
    mesh_(mesh),
    patches_(diffusionPatches(mesh)),
    nFaces_(0)
{
    for (const label patchi : patches_) nFaces_ += mesh.boundary()[patchi].size();
}


void Foam::voidFractionModels::foamHaloExchange::exchange
(
    rust::Slice<const double> local,
    rust::Slice<double> remote
)
{
    if (!Pstream::parRun() || nFaces_ == 0) return;
    if (local.size() % size_t(nFaces_) != 0 || remote.size() != local.size())
    {
        FatalErrorInFunction
            << "halo exchange of " << local.size() << " values into " << remote.size()
            << " for " << nFaces_ << " processor faces: expected whole blocks of the faces"
            << abort(FatalError);
    }
    const label nFields = label(local.size())/nFaces_;
    sendBuffer_.setSize(label(local.size()));
    receiveBuffer_.setSize(label(local.size()));

    // One message per processor patch (per neighbour rank) with every field: the patch's
    // faces of field 0, then of field 1, ... Face k of a processor patch is face k of its
    // neighbour's, so the other side's block k is the cell across face k.
    const label firstRequest = UPstream::nRequests();
    label offset = 0;
    for (const label patchi : patches_)
    {
        const processorFvPatch& patch = refCast<const processorFvPatch>(mesh_.boundary()[patchi]);
        const label size = patch.size();
        scalar* send = sendBuffer_.begin() + nFields*offset;
        for (label j = 0; j < nFields; ++j)
        {
            for (label k = 0; k < size; ++k) send[j*size + k] = local[j*nFaces_ + offset + k];
        }
        const std::streamsize bytes = nFields*size*sizeof(scalar);
        UIPstream::read
        (
            UPstream::commsTypes::nonBlocking, patch.neighbProcNo(),
            reinterpret_cast<char*>(receiveBuffer_.begin() + nFields*offset), bytes,
            patch.tag(), patch.comm()
        );
        UOPstream::write
        (
            UPstream::commsTypes::nonBlocking, patch.neighbProcNo(),
            reinterpret_cast<const char*>(send), bytes, patch.tag(), patch.comm()
        );
        offset += size;
    }
    UPstream::waitRequests(firstRequest);

    offset = 0;
    for (const label patchi : patches_)
    {
        const label size = mesh_.boundary()[patchi].size();
        const scalar* received = receiveBuffer_.cbegin() + nFields*offset;
        for (label j = 0; j < nFields; ++j)
        {
            for (label k = 0; k < size; ++k) remote[j*nFaces_ + offset + k] = received[j*size + k];
        }
        offset += size;
    }
}


double Foam::voidFractionModels::foamHaloExchange::reduce_max(double x)
{
    scalar v = x;
    reduce(v, maxOp<scalar>());
    return v;
}


double Foam::voidFractionModels::foamHaloExchange::reduce_min(double x)
{
    scalar v = x;
    reduce(v, minOp<scalar>());
    return v;
}


void Foam::voidFractionModels::foamHaloExchange::reduce_max_in_place(rust::Slice<double> values)
{
    if (!Pstream::parRun()) return;
    list_.setSize(label(values.size()));
    forAll(list_, k) list_[k] = values[k];
    Pstream::listCombineGather(list_, maxEqOp<scalar>());
    Pstream::listCombineScatter(list_);
    forAll(list_, k) values[k] = list_[k];
}


Foam::voidFractionModels::diffusion::diffusion
(
    const dictionary& couplingDict,
    const fvMesh& mesh
)
:
    voidFractionModel(mesh),
    halo_(mesh),
    model_(makeDiffusion(couplingDict.subOrEmptyDict("diffusionProps"), mesh, halo_.patches())),
    smoothExchange_(couplingDict.subOrEmptyDict("diffusionProps").getOrDefault<bool>("smoothExchange", true)),
    loggedSubsteps_(-1)
{
    Info<< "diffusion voidage: whole-mesh sweeps " << std::string(model_->diffusion_sweeps()).c_str()
        << endl;
}


Foam::voidageTotals Foam::voidFractionModels::diffusion::compute
(
    const particleSlots& particles,
    volScalarField& voidfraction,
    scalarField& particleVoidfraction
)
{
    const voidageTotals totals = checkedStep("diffusion voidage", [&]
    {
        return model_->compute_on_mesh
        (
            particles.positionSlice(), particles.radiusSlice(), particles.cellSlice(),
            halo_,
            flatMutable(voidfraction.primitiveFieldRef()), flatMutable(particleVoidfraction)
        );
    });
    voidfraction.correctBoundaryConditions();
    // Equal on every rank (the stability limit is reduced over the ranks).
    const label substeps = label(totals.substeps);
    if (substeps != loggedSubsteps_)
    {
        Info<< "diffusion voidage: " << substeps << " explicit sub-steps per coupling step"
            << (substeps == 0 ? " (no coarse particle: PCM)" : "") << endl;
        loggedSubsteps_ = substeps;
    }
    return totals;
}


void Foam::voidFractionModels::diffusion::smoothExchange
(
    volScalarField& Ksl,
    volVectorField& Us
)
{
    if (!smoothExchange_) return;
    checkedStep("diffusion smoothExchange", [&]
    {
        return model_->smooth_exchange
        (
            halo_, flatMutable(Ksl.primitiveFieldRef()), flatMutable(Us.primitiveFieldRef())
        );
    });
}

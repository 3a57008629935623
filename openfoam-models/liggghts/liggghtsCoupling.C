// LIGGGHTS headers first (Foam::Pair vs LAMMPS_NS::Pair); included as <liggghts/...> because
// -I/usr/include/liggghts would hide the system <error.h> and <memory.h>.
#include <mpi.h>
#include <liggghts/library.h>
#include <liggghts/library_cfd_coupling.h>

#include "liggghtsCoupling.H"
#include "logFile.H"
#include "error.H"
#include "IOstreams.H"
#include "OSspecific.H"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

// The velocity-Verlet state between two DEM steps is x, v and the force and torque of the last
// step (the next step's first half kick reads them). A restart file keeps x and v only, and
// LIGGGHTS recomputes f at the set-up of the continued run, without the implicit-drag increment
// that couple/cfd/force/implicit (CrankNicolson) adds to f in end_of_step; the restart run then
// starts from a slightly different state. This fix carries f and torque through the restart.
#define RESTART_FORCE_FIX "couplingRestartForce"

namespace
{
    // Fix of liggghts-case/coupling.lmp: per particle, mean |contact force| over the DEM steps
    // of the last coupling step (fix ave/atom 1 N N).
    const char* const contactForceFix = "contactForceDem";

    // Per-atom data of a fix: its vector if nComponents == 1, else its array; null where this
    // rank holds none (a rank without atoms may have no array).
    void* fixPerAtom(void* lmp, const char* fixId, int nComponents)
    {
        return lammps_extract_fix(lmp, const_cast<char*>(fixId), 1, nComponents == 1 ? 1 : 2, 0, 0);
    }

    // Number of atoms this rank holds, and their tags (1-based particle ids).
    int localAtomCount(void* lmp)
    {
        return *static_cast<int*>(lammps_extract_global(lmp, const_cast<char*>("nlocal")));
    }

    const int* localAtomTags(void* lmp)
    {
        return static_cast<int*>(lammps_extract_atom(lmp, const_cast<char*>("id")));
    }

    // Whether the fix has per-atom data on any rank (collective).
    bool fixExists(void* lmp, MPI_Comm comm, const char* fixId, int nComponents)
    {
        int here = fixPerAtom(lmp, fixId, nComponents) ? 1 : 0;
        int anywhere = 0;
        MPI_Allreduce(&here, &anywhere, 1, MPI_INT, MPI_MAX, comm);
        return anywhere != 0;
    }

    // The fix's per-atom values (they migrate with the atoms) into a tag-indexed array of every
    // rank, zero for a tag no rank holds, summed over the ranks as data_liggghts_to_of does for
    // x (collective). Separate buffers: MPI_IN_PLACE is an old-style cast.
    void gatherFixByTag
    (
        void* lmp,
        MPI_Comm comm,
        const char* fixId,
        int nComponents,
        int slots,
        double* out
    )
    {
        const size_t n = size_t(nComponents)*size_t(slots);
        std::vector<double> local(n, 0.0);
        const void* data = fixPerAtom(lmp, fixId, nComponents);
        const int nlocal =
            data ? localAtomCount(lmp) : 0;
        const int* tag = localAtomTags(lmp);
        for (int i = 0; i < nlocal; ++i)
        {
            const int slot = tag[i] - 1;
            if (slot < 0 || slot >= slots) continue;
            for (int k = 0; k < nComponents; ++k)
            {
                local[size_t(nComponents)*size_t(slot) + size_t(k)] = nComponents == 1
                    ? static_cast<const double*>(data)[i]
                    : static_cast<double* const*>(data)[i][k];
            }
        }
        if (n > 0)
        {
            MPI_Allreduce(local.data(), out, int(n), MPI_DOUBLE, MPI_SUM, comm);
        }
    }
}

struct Foam::liggghtsCoupling::implementation
{
    void* lmp = nullptr;
    MPI_Comm comm = MPI_COMM_NULL;
    bool startedMpi = false;
    bool firstRun = true;
    bool implicitDrag = false;
    label couplingInterval = 1;
    int slots = 0;
    // LIGGGHTS-allocated arrays (double** with contiguous rows).
    double** x = nullptr;
    double** v = nullptr;
    double** radius = nullptr;
    double** force = nullptr;
    double** torque = nullptr;
    double** ksl = nullptr;
    double** uf = nullptr;
    // Mean |contact force| per slot [N] (fix contactForceDem), empty when the script lacks the
    // fix or its averaging windows do not end on the coupling steps.
    bool haveContactForce = false;
    std::vector<double> contactForce;
    // push(): 1 + the local index of this rank's atom of each slot (0 for the others, and
    // for all of them between calls); push() and pull(): the rows sent to and received from
    // the other ranks.
    std::vector<int> localIndexOf;
    std::vector<double> sent;
    std::vector<double> received;
    std::vector<int> counts;
    std::vector<int> offsets;
    // shareRows(): per rank, the number of values it sends and its number to maximise.
    std::vector<int> countsAndNumbers;

    // Every rank's sent rows to every rank, in rank order, into received: one MPI_Allgather
    // of the counts, each with a number of the rank (highest: in, this rank's; out, the
    // largest over the ranks), and one MPI_Allgatherv. Returns the number of values received.
    int shareRows(int& highest)
    {
        int nRanks = 1;
        MPI_Comm_size(comm, &nRanks);
        const int mine[2] = {int(sent.size()), highest};
        countsAndNumbers.resize(2*size_t(nRanks));
        MPI_Allgather(mine, 2, MPI_INT, countsAndNumbers.data(), 2, MPI_INT, comm);
        counts.resize(size_t(nRanks));
        offsets.resize(size_t(nRanks));
        int total = 0;
        for (int r = 0; r < nRanks; ++r)
        {
            counts[size_t(r)] = countsAndNumbers[2*size_t(r)];
            offsets[size_t(r)] = total;
            total += counts[size_t(r)];
            highest = std::max(highest, countsAndNumbers[2*size_t(r) + 1]);
        }
        received.resize(size_t(std::max(total, 1)));
        MPI_Allgatherv
        (
            sent.data(), int(sent.size()), MPI_DOUBLE, received.data(), counts.data(),
            offsets.data(), MPI_DOUBLE, comm
        );
        return total;
    }

    static void release(double**& array)
    {
        if (array)
        {
            free(array[0]);
            free(array);
            array = nullptr;
        }
    }

    void allocate(int n)
    {
        release(x); release(v); release(radius); release(force); release(torque);
        release(ksl); release(uf);
        // allocate_external aborts on a length below 1: keep one slot for an empty run.
        const int length = n < 1 ? 1 : n;
        allocate_external_double(x, 3, length, 0.0, lmp);
        allocate_external_double(v, 3, length, 0.0, lmp);
        allocate_external_double(radius, 1, length, 0.0, lmp);
        allocate_external_double(force, 3, length, 0.0, lmp);
        allocate_external_double(torque, 3, length, 0.0, lmp);
        allocate_external_double(ksl, 1, length, 0.0, lmp);
        allocate_external_double(uf, 3, length, 0.0, lmp);
        localIndexOf.assign(size_t(length), 0);
        slots = n;
    }
};


Foam::liggghtsCoupling::liggghtsCoupling
(
    const fileName& script,
    const List<Pair<string>>& variables,
    bool implicitDrag,
    label couplingInterval
)
:
    impl_(new implementation)
{
    impl_->implicitDrag = implicitDrag;
    impl_->couplingInterval = couplingInterval;
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised)
    {
        MPI_Init(nullptr, nullptr);
        impl_->startedMpi = true;
    }
    MPI_Comm_dup(MPI_COMM_WORLD, &impl_->comm);

    // LIGGGHTS ends a run it refuses (a missing restart file, a bad input line) with
    // MPI_Abort, which drops what stdout still buffers: its error message, even its banner,
    // never reached a piped log. Line-buffered, each of its lines is out before the abort
    // (glibc flushes what OpenFOAM has written so far when the buffering changes).
    std::fflush(stdout);
    std::setvbuf(stdout, nullptr, _IOLBF, BUFSIZ);

    // The log goes to log.liggghts, or, when an earlier run (the part before a continued run,
    // a refused one) left one, to log.liggghts_1, _2, ...: LIGGGHTS truncates the file it is
    // given, so the earlier DEM log would be lost. Rank 0 writes it; every rank looks before any
    // rank opens LIGGGHTS (the barrier), so all choose the same name.
    const std::string logName(firstFreeName("log.liggghts", ""));
    MPI_Barrier(impl_->comm);
    if (logName != "log.liggghts")
    {
        Info<< "LIGGGHTS log: " << logName.c_str() << " (log.liggghts and the others are"
            << " kept from earlier runs)" << endl;
    }

    // "-screen none" crashes 3.8.0 (insert/pack writes to the screen): keep it on stdout but
    // quiet the echo.
    // couplingInterval sets the averaging window of the contactForceDem fix.
    std::vector<std::string> args
    {
        "liggghts", "-log", logName, "-echo", "none",
        "-var", "couplingInterval", std::to_string(couplingInterval)
    };
    for (const Pair<string>& v : variables)
    {
        args.insert(args.end(), {"-var", v.first(), v.second()});
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(&a[0]);
    lammps_open(static_cast<int>(argv.size()), argv.data(), impl_->comm, &impl_->lmp);

    if (!Foam::isFile(script))
    {
        FatalErrorInFunction
            << "LIGGGHTS script " << script << " (demScript) not found"
            << " relative to " << Foam::cwd() << exit(FatalError);
    }
    lammps_file(impl_->lmp, const_cast<char*>(script.c_str()));
    // Per-atom store of the force and torque at a restart (saveForcesForRestart): defined after
    // the script's read_restart, so LIGGGHTS hands it the values of the restart file.
    lammps_command
    (
        impl_->lmp,
        const_cast<char*>
        (
            "fix " RESTART_FORCE_FIX " all property/atom " RESTART_FORCE_FIX
            " vector yes no no 0 0 0 0 0 0"
        )
    );
    // Set up the fixes once so that the coupling arrays exist before the first pull.
    lammps_command(impl_->lmp, const_cast<char*>("run 0"));
    impl_->firstRun = false;

    // fix ave/atom 1 N N closes its windows at multiples of N of the DEM step count; the
    // solver pulls every N steps from here, so the two agree only if this step is a multiple.
    // Agreed over the ranks, since pullContactForce() is collective.
    impl_->haveContactForce = fixExists(impl_->lmp, impl_->comm, contactForceFix, 1);
    const int64_t step = *static_cast<int64_t*>
    (
        lammps_extract_global(impl_->lmp, "ntimestep")
    );
    if (impl_->haveContactForce && step % couplingInterval != 0)
    {
        WarningInFunction
            << "DEM step " << step << " at the start is not a multiple of couplingInterval "
            << couplingInterval << ": fix " << contactForceFix << " would average across"
            << " coupling steps; its contact forces are not used." << endl;
        impl_->haveContactForce = false;
    }
}


Foam::liggghtsCoupling::~liggghtsCoupling()
{
    implementation::release(impl_->x);
    implementation::release(impl_->v);
    implementation::release(impl_->radius);
    implementation::release(impl_->force);
    implementation::release(impl_->torque);
    implementation::release(impl_->ksl);
    implementation::release(impl_->uf);
    if (impl_->lmp)
    {
        lammps_close(impl_->lmp);
    }
    if (impl_->comm != MPI_COMM_NULL)
    {
        MPI_Comm_free(&impl_->comm);
    }
    if (impl_->startedMpi)
    {
        MPI_Finalize();
    }
}


Foam::scalar Foam::liggghtsCoupling::demTimeStep() const
{
    return *static_cast<double*>(lammps_extract_global(impl_->lmp, const_cast<char*>("dt")));
}


bool Foam::liggghtsCoupling::variable(const std::string& name, scalar& value) const
{
    std::string copy(name);
    // An equal-style variable comes back as a malloc'ed double; unknown names give null.
    void* result = lammps_extract_variable(impl_->lmp, &copy[0], nullptr);
    if (!result) return false;
    value = *static_cast<double*>(result);
    free(result);
    return true;
}


void Foam::liggghtsCoupling::run(label nSteps)
{
    const std::string line =
        "run " + std::to_string(nSteps) + (impl_->firstRun ? "" : " pre no post no");
    lammps_command(impl_->lmp, const_cast<char*>(line.c_str()));
    impl_->firstRun = false;
}


namespace
{
    // Local atoms' force and torque rows and the restart store (6 values per atom).
    struct forceRows
    {
        int nlocal;
        double** f;
        double** torque;
        double** store;
    };

    forceRows localForceRows(void* lmp)
    {
        return
        {
            localAtomCount(lmp),
            static_cast<double**>(lammps_extract_atom(lmp, const_cast<char*>("f"))),
            static_cast<double**>(lammps_extract_atom(lmp, const_cast<char*>("torque"))),
            static_cast<double**>
            (
                lammps_extract_fix(lmp, const_cast<char*>(RESTART_FORCE_FIX), 1, 2, 0, 0)
            )
        };
    }
}


void Foam::liggghtsCoupling::saveForcesForRestart()
{
    const forceRows rows(localForceRows(impl_->lmp));
    for (int i = 0; i < rows.nlocal; ++i)
    {
        for (int k = 0; k < 3; ++k)
        {
            rows.store[i][k] = rows.f[i][k];
            rows.store[i][3 + k] = rows.torque ? rows.torque[i][k] : 0;
        }
    }
}


bool Foam::liggghtsCoupling::restoreForcesOfRestart()
{
    const forceRows rows(localForceRows(impl_->lmp));
    // A restart written without the store (an older build) holds zeros: every particle feels
    // gravity, so a stored force of zero everywhere means there is nothing to restore.
    int stored = 0;
    for (int i = 0; i < rows.nlocal && !stored; ++i)
    {
        for (int k = 0; k < 6; ++k)
        {
            if (rows.store[i][k] != 0) stored = 1;
        }
    }
    int any = 0;
    MPI_Allreduce(&stored, &any, 1, MPI_INT, MPI_MAX, impl_->comm);
    if (!any) return false;
    for (int i = 0; i < rows.nlocal; ++i)
    {
        for (int k = 0; k < 3; ++k)
        {
            rows.f[i][k] = rows.store[i][k];
            if (rows.torque) rows.torque[i][k] = rows.store[i][3 + k];
        }
    }
    return true;
}


void Foam::liggghtsCoupling::pullPushedArrays()
{
    const int n = impl_->slots;
    if (n < 1) return;
    void* lmp = impl_->lmp;
    const MPI_Comm comm = impl_->comm;
    if (fixExists(lmp, comm, "dragforce", 3))
    {
        gatherFixByTag(lmp, comm, "dragforce", 3, n, impl_->force[0]);
    }
    if (impl_->implicitDrag && fixExists(lmp, comm, "Ksl", 1) && fixExists(lmp, comm, "uf", 3))
    {
        gatherFixByTag(lmp, comm, "Ksl", 1, n, impl_->ksl[0]);
        gatherFixByTag(lmp, comm, "uf", 3, n, impl_->uf[0]);
    }
    else
    {
        std::fill(impl_->ksl[0], impl_->ksl[0] + n, 0.0);
    }
}


void Foam::liggghtsCoupling::command(const std::string& line)
{
    lammps_command(impl_->lmp, const_cast<char*>(line.c_str()));
}


Foam::label Foam::liggghtsCoupling::pull()
{
    implementation& d = *impl_;
    // What data_liggghts_to_of does for x, v and radius, and tag_max before it, in two
    // collective calls instead of seven (each data_liggghts_to_of asks for tag_max too),
    // without the sums over the ranks of the whole tag-indexed arrays: each rank sends its
    // atoms' rows (tag, x, v, radius) to all, and every rank files them by tag; a tag no rank
    // holds keeps zeros, as in those sums.
    constexpr int rowWidth = 8;
    void* lmp = d.lmp;
    const int nlocal = localAtomCount(lmp);
    const int* tag = localAtomTags(lmp);
    double** const x = static_cast<double**>(lammps_extract_atom(lmp, const_cast<char*>("x")));
    double** const v = static_cast<double**>(lammps_extract_atom(lmp, const_cast<char*>("v")));
    const double* radius =
        static_cast<double*>(lammps_extract_atom(lmp, const_cast<char*>("radius")));
    std::vector<double>& sent = d.sent;
    sent.clear();
    int maxTag = 0;
    for (int i = 0; i < nlocal; ++i)
    {
        maxTag = std::max(maxTag, tag[i]);
        sent.insert
        (
            sent.end(),
            {double(tag[i]), x[i][0], x[i][1], x[i][2], v[i][0], v[i][1], v[i][2], radius[i]}
        );
    }
    const double* rows = sent.data();
    int total = int(sent.size());
    int nRanks = 1;
    MPI_Comm_size(d.comm, &nRanks);
    if (nRanks > 1)
    {
        total = d.shareRows(maxTag);
        rows = d.received.data();
    }
    if (maxTag != d.slots || !d.x)
    {
        d.allocate(maxTag);
    }
    if (maxTag > 0)
    {
        const size_t n = size_t(maxTag);
        std::fill(d.x[0], d.x[0] + 3*n, 0.0);
        std::fill(d.v[0], d.v[0] + 3*n, 0.0);
        std::fill(d.radius[0], d.radius[0] + n, 0.0);
        for (int e = 0; e + rowWidth <= total; e += rowWidth)
        {
            const double* row = rows + e;
            const int slot = int(row[0]) - 1;
            if (slot < 0) continue;
            std::copy(row + 1, row + 4, d.x[slot]);
            std::copy(row + 4, row + 7, d.v[slot]);
            d.radius[0][slot] = row[7];
        }
    }
    if (d.haveContactForce)
    {
        pullContactForce();
    }
    return d.slots;
}


void Foam::liggghtsCoupling::pullContactForce()
{
    impl_->contactForce.assign(size_t(impl_->slots), 0.0);
    gatherFixByTag
    (
        impl_->lmp, impl_->comm, contactForceFix, 1, impl_->slots, impl_->contactForce.data()
    );
}


bool Foam::liggghtsCoupling::hasContactForce() const
{
    return impl_->haveContactForce;
}


const double* Foam::liggghtsCoupling::contactForceMagnitude() const
{
    return impl_->contactForce.data();
}


Foam::label Foam::liggghtsCoupling::nSlots() const
{
    return impl_->slots;
}


const double* Foam::liggghtsCoupling::positions() const
{
    return impl_->x[0];
}


const double* Foam::liggghtsCoupling::velocities() const
{
    return impl_->v[0];
}


const double* Foam::liggghtsCoupling::radii() const
{
    return impl_->radius[0];
}


double* Foam::liggghtsCoupling::force()
{
    return impl_->force[0];
}


double* Foam::liggghtsCoupling::dragCoefficient()
{
    return impl_->ksl[0];
}


double* Foam::liggghtsCoupling::fluidVelocity()
{
    return impl_->uf[0];
}


void Foam::liggghtsCoupling::push()
{
    implementation& d = *impl_;
    if (d.slots < 1) return;

    // The per-atom properties of fix couple/cfd/force (and /implicit), which LIGGGHTS adds to
    // its atoms' force in post_force: dragforce, hdtorque (always zero: transfer_torque no
    // crashes 3.8.0), and with implicit drag Ksl and uf.
    void* lmp = d.lmp;
    const int nlocal = localAtomCount(lmp);
    const int* tag = localAtomTags(lmp);
    const auto perAtom = [&](const char* fixId, int nComponents) -> void*
    {
        if (nlocal == 0) return nullptr;  // a rank without atoms may have no arrays
        void* data = fixPerAtom(lmp, fixId, nComponents);
        if (!data)
        {
            FatalErrorInFunction
                << "LIGGGHTS has no per-atom fix " << fixId << " to take the fluid forces:"
                << " the DEM script needs fix couple/cfd/force"
                << (d.implicitDrag ? "/implicit" : "") << " (liggghts-case/coupling.lmp)"
                << exit(FatalError);
        }
        return data;
    };
    double** const drag = static_cast<double**>(perAtom("dragforce", 3));
    double** const torque = static_cast<double**>(perAtom("hdtorque", 3));
    double* const ksl = d.implicitDrag ? static_cast<double*>(perAtom("Ksl", 1)) : nullptr;
    double** const uf = d.implicitDrag ? static_cast<double**>(perAtom("uf", 3)) : nullptr;
    const double* const force = d.force[0];
    const double* const kslOf = d.ksl[0];
    const double* const ufOf = d.uf[0];

    // What data_of_to_liggghts does, without its sum over the ranks of every slot's values
    // (an MPI_Allreduce of the whole tag-indexed array per property and step): each rank's
    // atoms take its own values of their slots, and the values a rank holds for slots it
    // does not hold the atom of (non-zero only on the rank whose fluid cell hosts the
    // particle) go to the ranks that do, and are added there. The same sum, of those rows.
    for (int i = 0; i < nlocal; ++i)
    {
        const int slot = tag[i] - 1;
        if (slot < 0 || slot >= d.slots) continue;
        d.localIndexOf[slot] = i + 1;
        for (int k = 0; k < 3; ++k)
        {
            drag[i][k] = force[3*slot + k];
            torque[i][k] = 0;
        }
        if (ksl)
        {
            ksl[i] = kslOf[slot];
            for (int k = 0; k < 3; ++k) uf[i][k] = ufOf[3*slot + k];
        }
    }
    int nRanks = 1;
    MPI_Comm_size(d.comm, &nRanks);
    if (nRanks > 1)
    {
        // A row: the slot, its force, and with implicit drag its Ksl and uf.
        const int rowWidth = d.implicitDrag ? 8 : 4;
        std::vector<double>& sent = d.sent;
        sent.clear();
        for (int slot = 0; slot < d.slots; ++slot)
        {
            if (d.localIndexOf[slot]) continue;
            const double* f = force + 3*slot;
            const double* u = ufOf + 3*slot;
            const bool nonZero = f[0] != 0 || f[1] != 0 || f[2] != 0
             || (d.implicitDrag && (kslOf[slot] != 0 || u[0] != 0 || u[1] != 0 || u[2] != 0));
            if (!nonZero) continue;
            sent.insert(sent.end(), {double(slot), f[0], f[1], f[2]});  // exact: slots < 2^53
            if (d.implicitDrag) sent.insert(sent.end(), {kslOf[slot], u[0], u[1], u[2]});
        }
        int noNumber = 0;  // shareRows' per-rank number to maximise: none needed here
        const int total = d.shareRows(noNumber);
        for (int e = 0; e + rowWidth <= total; e += rowWidth)
        {
            const double* row = &d.received[size_t(e)];
            const int atom = d.localIndexOf[size_t(row[0])] - 1;
            if (atom < 0) continue;
            for (int k = 0; k < 3; ++k) drag[atom][k] += row[1 + k];
            if (ksl)
            {
                ksl[atom] += row[4];
                for (int k = 0; k < 3; ++k) uf[atom][k] += row[5 + k];
            }
        }
    }
    for (int i = 0; i < nlocal; ++i)
    {
        const int slot = tag[i] - 1;
        if (slot >= 0 && slot < d.slots) d.localIndexOf[slot] = 0;
    }
}

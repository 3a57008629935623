// LIGGGHTS headers first (Foam::Pair vs LAMMPS_NS::Pair); included as <liggghts/...> because
// -I/usr/include/liggghts would hide the system <error.h> and <memory.h>.
#include <mpi.h>
#include <liggghts/library.h>
#include <liggghts/library_cfd_coupling.h>

#include "liggghtsCoupling.H"
#include "error.H"
#include "IOstreams.H"
#include "OSspecific.H"

#include <cstdlib>
#include <string>
#include <vector>

struct Foam::liggghtsCoupling::implementation
{
    void* lmp = nullptr;
    MPI_Comm comm = MPI_COMM_NULL;
    bool startedMpi = false;
    bool firstRun = true;
    bool implicitDrag = false;
    int slots = 0;
    // LIGGGHTS-allocated arrays (double** with contiguous rows).
    double** x = nullptr;
    double** v = nullptr;
    double** radius = nullptr;
    double** force = nullptr;
    double** torque = nullptr;
    double** ksl = nullptr;
    double** uf = nullptr;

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
        slots = n;
    }
};


Foam::liggghtsCoupling::liggghtsCoupling
(
    const fileName& script,
    const List<Pair<string>>& variables,
    bool implicitDrag
)
:
    impl_(new implementation)
{
    impl_->implicitDrag = implicitDrag;
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised)
    {
        MPI_Init(nullptr, nullptr);
        impl_->startedMpi = true;
    }
    MPI_Comm_dup(MPI_COMM_WORLD, &impl_->comm);

    // "-screen none" crashes 3.8.0 (insert/pack writes to the screen): keep it on stdout but
    // quiet the echo; the log goes to log.liggghts.
    std::vector<std::string> args{"liggghts", "-log", "log.liggghts", "-echo", "none"};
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
    // Set up the fixes once so that the coupling arrays exist before the first pull.
    lammps_command(impl_->lmp, const_cast<char*>("run 0"));
    impl_->firstRun = false;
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


void Foam::liggghtsCoupling::command(const std::string& line)
{
    lammps_command(impl_->lmp, const_cast<char*>(line.c_str()));
}


Foam::label Foam::liggghtsCoupling::pull()
{
    const int maxTag = liggghts_get_maxtag(impl_->lmp);
    if (maxTag != impl_->slots || !impl_->x)
    {
        impl_->allocate(maxTag);
    }
    if (maxTag > 0)
    {
        data_liggghts_to_of("x", "vector-atom", impl_->lmp, reinterpret_cast<void*&>(impl_->x), "double");
        data_liggghts_to_of("v", "vector-atom", impl_->lmp, reinterpret_cast<void*&>(impl_->v), "double");
        data_liggghts_to_of("radius", "scalar-atom", impl_->lmp, reinterpret_cast<void*&>(impl_->radius), "double");
    }
    return impl_->slots;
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
    if (impl_->slots > 0)
    {
        data_of_to_liggghts("dragforce", "vector-atom", impl_->lmp, impl_->force, "double");
        if (impl_->implicitDrag)
        {
            data_of_to_liggghts("Ksl", "scalar-atom", impl_->lmp, impl_->ksl, "double");
            data_of_to_liggghts("uf", "vector-atom", impl_->lmp, impl_->uf, "double");
        }
        // transfer_torque no crashes 3.8.0: always hand over a zero torque.
        data_of_to_liggghts("hdtorque", "vector-atom", impl_->lmp, impl_->torque, "double");
    }
}

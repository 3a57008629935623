// Communication across the processor boundaries of a decomposed mesh, as the Rust diffusion
// models need it (coupling_core::voidage::Halo). Plain C++ (no OpenFOAM headers): the cxx glue
// is compiled without them. The OpenFOAM side derives from it (see voidFractionModels/diffusion).
#ifndef COUPLING_HALO_EXCHANGE_H
#define COUPLING_HALO_EXCHANGE_H

#include "rust/cxx.h"

namespace coupling
{

class HaloExchange
{
public:
    virtual ~HaloExchange() = default;

    //- local[i]: this rank's value in the cell next to processor face i (the order of the
    //  processor faces given to the model); writes the other side's value into remote[i].
    //  Collective. Must not throw (an MPI failure aborts the run).
    virtual void exchange(rust::Slice<const double> local, rust::Slice<double> remote) = 0;

    //- Global reductions (collective)
    virtual double reduce_max(double x) = 0;
    virtual double reduce_min(double x) = 0;
    virtual void reduce_max_in_place(rust::Slice<double> values) = 0;
};

//- The one-rank exchange: no processor faces, reductions are the identity.
class SerialHaloExchange
:
    public HaloExchange
{
public:
    void exchange(rust::Slice<const double>, rust::Slice<double> remote) override
    {
        for (double& r : remote) r = 0;
    }
    double reduce_max(double x) override { return x; }
    double reduce_min(double x) override { return x; }
    void reduce_max_in_place(rust::Slice<double>) override {}
};

} // End namespace coupling

#endif

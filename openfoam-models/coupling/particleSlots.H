/*---------------------------------------------------------------------------*\
Description
    The particle data of one coupling step as the models see them: the
    LIGGGHTS arrays (indexed by tag - 1, an empty slot has radius 0) and the
    host cell of each slot on this rank (-1: not here), as zero-copy slices
    for the Rust side.

\*---------------------------------------------------------------------------*/

#ifndef particleSlots_H
#define particleSlots_H

#include "label.H"
#include "coupling-shim/src/lib.rs.h"

namespace Foam
{

typedef coupling::VoidageSummary voidageTotals;

struct particleSlots
{
    label n = 0;
    const double* positions = nullptr;
    const double* velocities = nullptr;
    const double* radii = nullptr;
    const int32_t* cells = nullptr;

    rust::Slice<const double> positionSlice() const { return {positions, size_t(3*n)}; }
    rust::Slice<const double> velocitySlice() const { return {velocities, size_t(3*n)}; }
    rust::Slice<const double> radiusSlice() const { return {radii, size_t(n)}; }
    rust::Slice<const int32_t> cellSlice() const { return {cells, size_t(n)}; }
};

//- Zero-copy views of OpenFOAM fields for the bridge
template<class Type>
inline rust::Slice<const double> flat(const Field<Type>& f)
{
    return {reinterpret_cast<const double*>(f.cdata()), size_t(f.size()*pTraits<Type>::nComponents)};
}

template<class Type>
inline rust::Slice<double> flatMutable(Field<Type>& f)
{
    return {reinterpret_cast<double*>(f.data()), size_t(f.size()*pTraits<Type>::nComponents)};
}

} // End namespace Foam

#endif

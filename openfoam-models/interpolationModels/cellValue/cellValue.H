/*---------------------------------------------------------------------------*\
Class
    Foam::interpolationModels::cellValue

Description
    The value of the cell that holds the particle centre (CFDEM's default).
    With it, the momentum given to the fluid equals minus the sum of the
    fluid forces on the particles exactly.

Usage
    \verbatim
    interpolationModel cellValue;
    \endverbatim

SourceFiles
    cellValue.C

\*---------------------------------------------------------------------------*/

#ifndef interpolationModels_cellValue_H
#define interpolationModels_cellValue_H

#include "interpolationModel.H"

namespace Foam
{
namespace interpolationModels
{

class cellValue
:
    public interpolationModel
{
public:

    TypeName("cellValue");

    cellValue(const dictionary& couplingDict, const fvMesh& mesh);

    void interpolate
    (
        const volVectorField& field,
        const particleSlots& particles,
        rust::Slice<double> out
    ) override;
};

} // End namespace interpolationModels
} // End namespace Foam

#endif

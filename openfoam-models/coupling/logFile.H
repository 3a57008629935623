/*---------------------------------------------------------------------------*\
Description
    The coupling's log files: postProcessing/cfdDemCoupling/<startTime>/<name>
    on the master rank. A file of that name from an earlier run is kept: the
    new one gets a suffix (<stem>_1.csv, ...), as OpenFOAM's function objects
    do, so nothing already written is lost.

\*---------------------------------------------------------------------------*/

#ifndef logFile_H
#define logFile_H

#include "Time.H"
#include "OFstream.H"
#include "OSspecific.H"
#include "autoPtr.H"

namespace Foam
{

//- stem + ext, or, when a file of that name exists (an earlier run's), the first free one of
//  stem_1 + ext, stem_2 + ext, ...
inline fileName firstFreeName(const fileName& stem, const word& ext)
{
    fileName file(stem + ext);
    for (label n = 1; isFile(file); ++n)
    {
        file = stem + "_" + Foam::name(n) + ext;
    }
    return file;
}

inline autoPtr<OFstream> newLogFile
(
    const Time& runTime,
    const word& startTimeName,
    const word& stem
)
{
    const fileName dir
    (
        runTime.globalPath()/"postProcessing"/"cfdDemCoupling"/startTimeName
    );
    mkDir(dir);
    autoPtr<OFstream> os(new OFstream(firstFreeName(dir/stem, ".csv")));
    os().precision(12);
    return os;
}

} // End namespace Foam

#endif

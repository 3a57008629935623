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
    fileName file(dir/(stem + ".csv"));
    for (label n = 1; isFile(file); ++n)
    {
        file = dir/(stem + "_" + Foam::name(n) + ".csv");
    }
    autoPtr<OFstream> os(new OFstream(file));
    os().precision(12);
    return os;
}

} // End namespace Foam

#endif

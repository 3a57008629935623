/*---------------------------------------------------------------------------*\
Description
    Error reporting shared by the model families: an unknown model name
    lists the valid names, an unknown keyword the valid keywords; an error
    raised by the Rust side while a model is set up becomes a FatalIOError
    against the dictionary it came from.

\*---------------------------------------------------------------------------*/

#ifndef modelSelection_H
#define modelSelection_H

#include "dictionary.H"
#include "wordList.H"
#include "error.H"
#include "rust/cxx.h"

namespace Foam
{

inline void unknownModel
(
    const dictionary& dict,
    const word& keyword,
    const word& name,
    const wordList& valid
)
{
    FatalIOErrorInFunction(dict)
        << "Unknown " << keyword << " '" << name << "' in " << dict.name() << nl
        << "Valid " << keyword << " types are: " << valid
        << exit(FatalIOError);
}

//- The model name under keyword in dict; if it is missing, an error that lists
//  the valid names (OpenFOAM's own says only that the entry is not found)
inline word requiredModelName
(
    const dictionary& dict,
    const word& keyword,
    const wordList& valid
)
{
    if (!dict.found(keyword))
    {
        FatalIOErrorInFunction(dict)
            << "Keyword " << keyword << " is missing from " << dict.name() << nl
            << "Valid " << keyword << " types are: " << valid << exit(FatalIOError);
    }
    return dict.get<word>(keyword);
}

//- A required scalar keyword; if it is missing, an error that gives its
//  valid range
inline scalar requiredScalar(const dictionary& dict, const word& keyword, const char* range)
{
    if (!dict.found(keyword))
    {
        FatalIOErrorInFunction(dict)
            << "Keyword " << keyword << " is missing from " << dict.name()
            << ": give it a value in " << range << exit(FatalIOError);
    }
    return dict.get<scalar>(keyword);
}

//- Refuse any keyword of dict that is not in valid, naming the dictionary
inline void checkKeywords(const dictionary& dict, const wordList& valid)
{
    for (const word& key : dict.toc())
    {
        if (!valid.found(key))
        {
            FatalIOErrorInFunction(dict)
                << "Unknown keyword '" << key << "' in " << dict.name() << nl
                << "Valid keywords are: " << valid << exit(FatalIOError);
        }
    }
}

//- Run a Rust set-up call; its error message names the keyword and value
template<class Call>
inline auto checkedSetup(const dictionary& dict, Call&& call) -> decltype(call())
{
    try
    {
        return call();
    }
    catch (const rust::Error& e)
    {
        FatalIOErrorInFunction(dict)
            << "In " << dict.name() << ": " << e.what() << exit(FatalIOError);
    }
    return call();  // not reached: exit(FatalIOError) throws or aborts
}

//- Run a per-step Rust call; an error there is a bug or corrupt data
template<class Call>
inline auto checkedStep(const char* what, Call&& call) -> decltype(call())
{
    try
    {
        return call();
    }
    catch (const rust::Error& e)
    {
        FatalErrorInFunction
            << what << ": " << e.what() << exit(FatalError);
    }
    return call();
}

} // End namespace Foam

#endif

// tetstream — the root of the library's exceptions.
//
// Everything the library throws on purpose derives from tetstream::Error, so
// a caller catches all of it in one place and tells the kinds apart where it
// cares:
//   Error
//     SettingError  a setting or an argument that makes no sense (this file)
//     RefineError   an input the engine cannot refine, a leaf below the floor (core/refine.h)
//     GridError     a grid that is missing, damaged or does not fit its criterion (criteria/grid_set.h)
//     FormatError   a malformed, truncated or incomplete file (stream/tets_file.h)
//     IoError       the operating system failed to read or write (stream/tets_file.h)
// Messages name the file, the place and what is wrong where they know them,
// and name settings in words, never by a command-line flag (the CLI adds
// those). Exceptions from the standard library (std::bad_alloc) and from
// OpenVDB that the library does not wrap pass through unchanged.
#pragma once

#include <stdexcept>

namespace tetstream {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A setting or argument out of its range, or settings that contradict
/// each other.
class SettingError : public Error {
public:
    using Error::Error;
};

}  // namespace tetstream

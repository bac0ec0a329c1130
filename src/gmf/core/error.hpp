// SPDX-License-Identifier: MIT
// Errors are exceptions at boundaries (docs/design.md): readers, validate() and loaders throw
// one of these with a message that names the file and place, or the field and its value. Expected
// failures of an algorithm (no hypothesis, degenerate input) are not errors: they come back as
// valid=false.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace gmf {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// A file could not be opened, read or written.
class IoError : public Error {
public:
    using Error::Error;
};

// A file was read but its content is not what its format promises.
class FormatError : public Error {
public:
    using Error::Error;
};

// An argument or option is out of its domain.
class InvalidArgument : public Error {
public:
    using Error::Error;
};

// Throws InvalidArgument with the parts streamed together when `ok` is false: the library's
// checks of options and shapes (TORCH_CHECK's form, but gmf's error type at the boundary;
// TORCH_CHECK stays inside the kernels).
template <typename... Parts>
void require(bool ok, const Parts&... parts) {
    if (ok) return;
    std::ostringstream message;
    (message << ... << parts);
    throw InvalidArgument(message.str());
}

}  // namespace gmf

// SPDX-License-Identifier: MIT
// What the fuzz targets share: the input as a string_view, and a check that aborts (so libFuzzer
// keeps the input as a crash) when a parser accepted an input but broke one of its promises.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace gmf::fuzz {

inline std::string_view as_bytes(const std::uint8_t* data, std::size_t size) {
    return {reinterpret_cast<const char*>(data), size};
}

[[noreturn]] inline void check_failed(const char* what, const char* file, int line) {
    std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", file, line, what);
    std::abort();
}

}  // namespace gmf::fuzz

#define GMF_FUZZ_CHECK(cond) \
    ((cond) ? (void)0 : ::gmf::fuzz::check_failed(#cond, __FILE__, __LINE__))

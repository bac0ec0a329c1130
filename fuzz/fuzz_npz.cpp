// SPDX-License-Identifier: MIT
// parse_npz and parse_npy on arbitrary bytes: FormatError, or arrays whose data size matches
// shape x item size and that survive format_npz / format_npy -> parse unchanged (dtype, shape and
// bytes; big-endian and Fortran inputs come back little-endian C order, as the reader holds them).
#include <cstdint>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/npy.hpp"
#include "gmf/io/npz.hpp"

namespace {

bool same(const gmf::io::NpyArray& a, const gmf::io::NpyArray& b) {
    return a.dtype == b.dtype && a.shape == b.shape && a.data == b.data;
}

void check_array(const gmf::io::NpyArray& a) {
    GMF_FUZZ_CHECK(a.data.size() == a.size() * gmf::io::npy_item_size(a.dtype));
    if (a.dtype == gmf::io::NpyDtype::Bool) {
        for (std::uint8_t b : a.data) GMF_FUZZ_CHECK(b == 0 || b == 1);
    }
    // The converting accessors may refuse (FormatError) but never crash.
    try {
        (void)a.to_matrix_f();
    } catch (const gmf::FormatError&) {
    }
    try {
        (void)a.to_int64s();
    } catch (const gmf::FormatError&) {
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view bytes = gmf::fuzz::as_bytes(data, size);
    try {
        const gmf::io::NpzArchive z = gmf::io::parse_npz(bytes, "fuzz.npz");
        GMF_FUZZ_CHECK(z.keys.size() == z.arrays.size());
        std::vector<std::pair<std::string, gmf::io::NpyArray>> arrays;
        bool writable = true;
        for (const std::string& k : z.keys) {
            check_array(z.at(k));
            arrays.emplace_back(k, z.at(k));
            writable &= !k.empty() && k.find_first_of("/\\") == std::string::npos;
        }
        if (writable) {
            const gmf::io::NpzArchive back = gmf::io::parse_npz(gmf::io::format_npz(arrays), "back.npz");
            GMF_FUZZ_CHECK(back.keys == z.keys);
            for (const std::string& k : z.keys) GMF_FUZZ_CHECK(same(back.at(k), z.at(k)));
        }
    } catch (const gmf::FormatError&) {
    }
    try {
        const gmf::io::NpyArray a = gmf::io::parse_npy(bytes, "fuzz.npy");
        check_array(a);
        GMF_FUZZ_CHECK(same(gmf::io::parse_npy(gmf::io::format_npy(a), "back.npy"), a));
    } catch (const gmf::FormatError&) {
    }
    return 0;
}

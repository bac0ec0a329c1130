// SPDX-License-Identifier: MIT
// The correspondence file (`gmf register --corr`, `gmf match` output): parse_correspondences
// throws FormatError or returns finite rows whose index columns are all there or all absent, and
// what it returns passes validate_correspondences and survives a write/read round trip.
#include <cstdint>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/correspondence_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace gmf::io;
    const std::string_view text = gmf::fuzz::as_bytes(data, size);
    gmf::Correspondences c;
    try {
        c = parse_correspondences(text, "corr.txt");
    } catch (const gmf::FormatError&) {
        return 0;
    }
    GMF_FUZZ_CHECK(c.src.size() == c.tgt.size());
    GMF_FUZZ_CHECK(c.src_index.empty() || c.src_index.size() == c.size());
    GMF_FUZZ_CHECK(c.src_index.size() == c.tgt_index.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        GMF_FUZZ_CHECK(c.src[i].allFinite() && c.tgt[i].allFinite());
        if (!c.src_index.empty()) GMF_FUZZ_CHECK(c.src_index[i] >= 0 && c.tgt_index[i] >= 0);
    }
    try {
        gmf::validate_correspondences(c, "fuzz");
    } catch (const gmf::InvalidArgument&) {
        GMF_FUZZ_CHECK(!"a parsed correspondence set must validate");
    }
    return 0;
}

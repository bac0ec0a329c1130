// SPDX-License-Identifier: MIT
// The three 3DMatch benchmark files (gt.log, gt.info, gt_overlap.log) on the same arbitrary text:
// each parser throws FormatError or returns entries with non-negative indices and finite values.
#include <cstdint>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/io/threedmatch.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    using namespace gmf::io;
    const std::string_view text = gmf::fuzz::as_bytes(data, size);
    try {
        for (const GtLogEntry& e : parse_gt_log(text, "gt.log")) {
            GMF_FUZZ_CHECK(e.i >= 0 && e.j >= 0 && e.n >= 0);
            GMF_FUZZ_CHECK(e.T.allFinite());
        }
    } catch (const gmf::FormatError&) {
    }
    try {
        for (const GtInfoEntry& e : parse_gt_info(text, "gt.info")) {
            GMF_FUZZ_CHECK(e.i >= 0 && e.j >= 0 && e.n >= 0);
            GMF_FUZZ_CHECK(e.info.allFinite());
        }
    } catch (const gmf::FormatError&) {
    }
    try {
        for (const OverlapEntry& e : parse_gt_overlap(text, "gt_overlap.log")) {
            GMF_FUZZ_CHECK(e.i >= 0 && e.j >= 0);
            GMF_FUZZ_CHECK(e.overlap >= 0.0 && e.overlap <= 1.0);
        }
    } catch (const gmf::FormatError&) {
    }
    return 0;
}

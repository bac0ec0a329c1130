// SPDX-License-Identifier: MIT
// The JSON inputs gmf reads from files it did not necessarily write: prepared.json
// (data/datasets/prepared_manifest.hpp) and the FPFH options it and the caches record
// (geometry/fpfh_json.hpp). Each throws FormatError / InvalidArgument or returns what validates.
#include <cstdint>
#include <nlohmann/json.hpp>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/data/datasets/prepared_manifest.hpp"
#include "gmf/geometry/fpfh_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text = gmf::fuzz::as_bytes(data, size);
    try {
        const gmf::data::PreparedManifest m =
            gmf::data::parse_prepared_manifest(text, "prepared.json");
        for (const auto& s : m.sets) GMF_FUZZ_CHECK(!s.root.empty());
        if (m.fpfh) m.fpfh->validate();  // throws InvalidArgument: a fuzz failure below
    } catch (const gmf::FormatError&) {
    }
    // The same bytes as bare FPFH options (a cache's record of them).
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text.begin(), text.end());
    } catch (const nlohmann::json::exception&) {  // parse_error, out_of_range (1e3000000)
        return 0;
    }
    try {
        const gmf::geometry::FPFHOptions o = gmf::geometry::fpfh_options_from_json(j, "fpfh");
        o.validate();
    } catch (const gmf::InvalidArgument&) {
    }
    return 0;
}

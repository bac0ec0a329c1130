// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/prepared_manifest.hpp"

#include <nlohmann/json.hpp>

#include "gmf/core/error.hpp"
#include "gmf/geometry/fpfh_json.hpp"
#include "gmf/io/mapped_file.hpp"

namespace gmf::data {

namespace {

using Json = nlohmann::json;

const Json& member(const Json& object, const std::string& key, const std::string& where,
                   const std::string& name) {
    if (!object.is_object()) throw FormatError(name + ": " + where + " is not an object");
    const auto it = object.find(key);
    if (it == object.end()) {
        throw FormatError(name + ": " + (where.empty() ? "" : where + ".") + key + ": missing");
    }
    return *it;
}

std::string text_member(const Json& object, const std::string& key, const std::string& where,
                        const std::string& name) {
    const Json& v = member(object, key, where, name);
    if (!v.is_string()) {
        throw FormatError(name + ": " + where + "." + key + ": a " + v.type_name() +
                          ", expected a string");
    }
    return v.get<std::string>();
}

}  // namespace

PreparedManifest parse_prepared_manifest(std::string_view text, const std::string& name) {
    Json j;
    try {
        j = Json::parse(text.begin(), text.end());
    } catch (const Json::exception& e) {
        // parse_error, and out_of_range for a number beyond double (fuzz_json found
        // "1e3000000" aborting the process when only parse_error was caught). nlohmann's message
        // names the byte; ours names the file first.
        throw FormatError(name + ": not JSON (" + e.what() + ")");
    }
    if (!j.is_object()) throw FormatError(name + ": a JSON " + j.type_name() + ", expected an object");
    PreparedManifest m;
    const Json& sets = member(j, "sets", "", name);
    if (!sets.is_array()) throw FormatError(name + ": sets: expected an array");
    for (std::size_t i = 0; i < sets.size(); ++i) {
        const std::string where = "sets[" + std::to_string(i) + "]";
        PreparedSet s;
        s.label = text_member(sets[i], "label", where, name);
        s.root = text_member(sets[i], "root", where, name);
        s.benchmark = text_member(sets[i], "benchmark", where, name);
        if (s.root.empty()) throw FormatError(name + ": " + where + ".root: empty");
        m.sets.push_back(std::move(s));
    }
    if (const auto it = j.find("fpfh"); it != j.end()) {
        try {
            m.fpfh = geometry::fpfh_options_from_json(*it, name + ": fpfh");
        } catch (const InvalidArgument& e) {
            throw FormatError(e.what());
        }
    }
    return m;
}

PreparedManifest read_prepared_manifest(const std::filesystem::path& dir) {
    const std::filesystem::path path = dir / "prepared.json";
    return parse_prepared_manifest(io::MappedFile(path).bytes(), path.string());
}

}  // namespace gmf::data

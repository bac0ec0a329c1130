// SPDX-License-Identifier: MIT
#include "gmf/io/correspondence_file.hpp"

#include <cstdio>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"

namespace gmf::io {

Correspondences read_correspondences(const std::filesystem::path& path) {
    return parse_correspondences(read_file(path), path.string());
}

Correspondences parse_correspondences(std::string_view text, const std::string& name) {
    Correspondences c;
    std::size_t line_no = 0, pos = 0;
    int columns = -1;
    while (pos < text.size()) {
        std::size_t end = text.find('\n', pos);
        if (end == std::string_view::npos) end = text.size();
        std::string line(text.substr(pos, end - pos));
        pos = end + 1;
        ++line_no;
        if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
        std::istringstream ss(line);
        double v[8];
        int n = 0;
        while (n < 8 && ss >> v[n]) ++n;
        std::string rest;
        if (n == 0 && !(ss.clear(), ss >> rest)) continue;  // blank line
        ss.clear();
        if ((n != 6 && n != 8) || (ss >> rest)) {
            throw FormatError(name + ": line " + std::to_string(line_no) +
                              ": expected 6 or 8 numbers (xs ys zs xt yt zt [src_index "
                              "tgt_index])");
        }
        if (columns < 0) columns = n;
        if (n != columns) {
            throw FormatError(name + ": line " + std::to_string(line_no) + ": " +
                              std::to_string(n) + " columns after " + std::to_string(columns) +
                              "-column lines");
        }
        const Eigen::Vector3d s(v[0], v[1], v[2]), t(v[3], v[4], v[5]);
        if (!s.allFinite() || !t.allFinite()) {
            throw FormatError(name + ": line " + std::to_string(line_no) +
                              ": non-finite coordinate");
        }
        c.src.push_back(s);
        c.tgt.push_back(t);
        if (n == 8) {
            if (v[6] < 0 || v[7] < 0 || v[6] != double(std::int64_t(v[6])) ||
                v[7] != double(std::int64_t(v[7]))) {
                throw FormatError(name + ": line " + std::to_string(line_no) +
                                  ": indices must be non-negative integers");
            }
            c.src_index.push_back(std::int64_t(v[6]));
            c.tgt_index.push_back(std::int64_t(v[7]));
        }
    }
    return c;
}

void write_correspondences(const std::filesystem::path& path, const Correspondences& c) {
    validate_correspondences(c, path.string().c_str());
    const bool idx = !c.src_index.empty() && !c.tgt_index.empty();
    std::string out = idx ? "# xs ys zs xt yt zt src_index tgt_index\n" : "# xs ys zs xt yt zt\n";
    char buf[256];
    for (std::size_t i = 0; i < c.size(); ++i) {
        // %.9g round-trips float32 exactly and keeps double clouds to ~1e-9 relative.
        int n = std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.9g %.9g %.9g", c.src[i].x(),
                              c.src[i].y(), c.src[i].z(), c.tgt[i].x(), c.tgt[i].y(),
                              c.tgt[i].z());
        out.append(buf, std::size_t(n));
        if (idx) {
            n = std::snprintf(buf, sizeof buf, " %lld %lld", (long long)c.src_index[i],
                              (long long)c.tgt_index[i]);
            out.append(buf, std::size_t(n));
        }
        out += '\n';
    }
    write_file_atomic(path, out);
}

}  // namespace gmf::io

// SPDX-License-Identifier: MIT
#include "gmf/io/correspondence_file.hpp"

#include <cmath>
#include <cstdio>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/text.hpp"

namespace gmf::io {

Correspondences read_correspondences(const std::filesystem::path& path) {
    return parse_correspondences(MappedFile(path).bytes(), path.string());
}

Correspondences parse_correspondences(std::string_view text, const std::string& name) {
    Correspondences c;
    detail::LineCursor cur(text);
    std::string_view line;
    int columns = -1;
    while (cur.next(&line)) {
        const int ln = cur.line_number();
        if (const auto hash = line.find('#'); hash != std::string_view::npos) {
            line = line.substr(0, hash);
        }
        const std::vector<std::string_view> tok = detail::split_fields(line);
        if (tok.empty()) continue;
        if (tok.size() != 6 && tok.size() != 8) {
            detail::fail(name, ln,
                         std::to_string(tok.size()) +
                             " values; expected 6 or 8 (xs ys zs xt yt zt [src_index tgt_index])");
        }
        const int n = int(tok.size());
        if (columns < 0) columns = n;
        if (n != columns) {
            detail::fail(name, ln,
                         std::to_string(n) + " values after " + std::to_string(columns) +
                             "-value lines");
        }
        double v[6];
        for (int k = 0; k < 6; ++k) {
            if (!detail::parse_double(tok[k], &v[k])) {
                detail::fail(name, ln, "not a number: " + detail::quote(tok[k]));
            }
            if (!std::isfinite(v[k])) {
                detail::fail(name, ln, "non-finite coordinate " + detail::quote(tok[k]));
            }
        }
        c.src.emplace_back(v[0], v[1], v[2]);
        c.tgt.emplace_back(v[3], v[4], v[5]);
        if (n == 8) {
            std::int64_t idx[2];
            for (int k = 0; k < 2; ++k) {
                if (!detail::parse_int64(tok[6 + k], &idx[k]) || idx[k] < 0) {
                    detail::fail(name, ln,
                                 "index " + detail::quote(tok[6 + k]) +
                                     " is not a non-negative integer");
                }
            }
            c.src_index.push_back(idx[0]);
            c.tgt_index.push_back(idx[1]);
        }
    }
    return c;
}

void write_correspondences(const std::filesystem::path& path, const Correspondences& c) {
    validate_correspondences(c, path.string().c_str());
    const bool idx = !c.src_index.empty() && !c.tgt_index.empty();
    std::string out = idx ? "# xs ys zs xt yt zt src_index tgt_index\n" : "# xs ys zs xt yt zt\n";
    for (std::size_t i = 0; i < c.size(); ++i) {
        // Shortest round-trip text: what is read back is exactly what was written.
        for (int k = 0; k < 3; ++k) out += detail::format_double(c.src[i][k]) + ' ';
        for (int k = 0; k < 3; ++k) {
            out += detail::format_double(c.tgt[i][k]);
            if (k < 2 || idx) out += ' ';
        }
        if (idx) out += std::to_string(c.src_index[i]) + ' ' + std::to_string(c.tgt_index[i]);
        out += '\n';
    }
    write_file_atomic(path, out);
}

void write_scored_correspondences(const std::filesystem::path& path, const Correspondences& c,
                                  const std::vector<std::uint8_t>& inlier_mask,
                                  const std::vector<double>& inlier_probability) {
    validate_correspondences(c, path.string().c_str());
    std::string text =
        "# xs ys zs xt yt zt src_index tgt_index inlier probability (gmf register --out-corr)\n";
    char line[256];
    for (std::size_t i = 0; i < c.size(); ++i) {
        const bool inlier = i < inlier_mask.size() && inlier_mask[i];
        const double p = i < inlier_probability.size() ? inlier_probability[i] : inlier;
        std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.9g %.9g %.9g %lld %lld %d %.6g\n",
                      c.src[i].x(), c.src[i].y(), c.src[i].z(), c.tgt[i].x(), c.tgt[i].y(),
                      c.tgt[i].z(),
                      static_cast<long long>(i < c.src_index.size() ? c.src_index[i] : -1),
                      static_cast<long long>(i < c.tgt_index.size() ? c.tgt_index[i] : -1),
                      int(inlier), p);
        text += line;
    }
    write_file_atomic(path, text);
}

}  // namespace gmf::io

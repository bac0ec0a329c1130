// SPDX-License-Identifier: MIT
#include "gmf/core/correspondences.hpp"

#include <string>

#include "gmf/core/error.hpp"

namespace gmf {

void validate_correspondences(const Correspondences& c, const char* what) {
    const std::size_t n = c.src.size();
    if (c.tgt.size() != n) {
        throw InvalidArgument(std::string(what) + ": " + std::to_string(n) + " source points but " +
                              std::to_string(c.tgt.size()) + " target points");
    }
    if ((!c.src_index.empty() && c.src_index.size() != n) ||
        (!c.tgt_index.empty() && c.tgt_index.size() != n)) {
        throw InvalidArgument(std::string(what) + ": index arrays do not match " +
                              std::to_string(n) + " correspondences");
    }
    for (std::size_t i = 0; i < n; ++i) {
        if (!c.src[i].allFinite() || !c.tgt[i].allFinite()) {
            throw InvalidArgument(std::string(what) + ": correspondence " + std::to_string(i) +
                                  " has a non-finite coordinate");
        }
    }
}

Correspondences select(const Correspondences& c, const std::vector<std::size_t>& indices) {
    Correspondences out;
    out.reserve(indices.size());
    const bool has_si = !c.src_index.empty(), has_ti = !c.tgt_index.empty();
    for (std::size_t i : indices) {
        if (i >= c.size()) {
            throw InvalidArgument("select: index " + std::to_string(i) + " out of range for " +
                                  std::to_string(c.size()) + " correspondences");
        }
        out.src.push_back(c.src[i]);
        out.tgt.push_back(c.tgt[i]);
        if (has_si) out.src_index.push_back(c.src_index[i]);
        if (has_ti) out.tgt_index.push_back(c.tgt_index[i]);
    }
    return out;
}

}  // namespace gmf

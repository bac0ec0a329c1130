// SPDX-License-Identifier: MIT
// One of N slices of a list (`--shard I/N` of `gmf evaluate` and `gmf prepare`): the I-th of N
// contiguous, near-equal blocks, so that neighbours (a scene's pairs, a sequence's windows) stay
// together and the N blocks in order are the whole list.
#pragma once

#include <cstddef>
#include <string>
#include <utility>

namespace gmf {

struct Shard {
    std::size_t index = 0;
    std::size_t count = 1;

    bool whole() const { return count == 1; }
    // [begin, end) of this block of n items: [I·n/N, (I+1)·n/N).
    std::pair<std::size_t, std::size_t> block(std::size_t n) const {
        return {index * n / count, (index + 1) * n / count};
    }
    std::string str() const { return std::to_string(index) + "/" + std::to_string(count); }
    // InvalidArgument unless 0 <= index < count.
    void validate() const;
};

// "I/N" -> Shard; InvalidArgument "--shard TEXT: ..." for anything else or I >= N.
Shard parse_shard(const std::string& text);

}  // namespace gmf

// SPDX-License-Identifier: MIT
#include "gmf/core/shard.hpp"

#include <stdexcept>

#include "gmf/core/error.hpp"

namespace gmf {

void Shard::validate() const {
    if (count == 0 || index >= count) {
        throw InvalidArgument("shard " + std::to_string(index) + " of " + std::to_string(count) +
                              ": needs 0 <= index < count");
    }
}

Shard parse_shard(const std::string& text) {
    Shard s;
    const auto slash = text.find('/');
    try {
        std::size_t used = 0, used2 = 0;
        if (slash == std::string::npos || slash == 0 || text[0] == '-' ||
            (slash + 1 < text.size() && text[slash + 1] == '-')) {
            throw std::invalid_argument("not I/N");
        }
        s.index = std::stoul(text.substr(0, slash), &used);
        s.count = std::stoul(text.substr(slash + 1), &used2);
        if (used != slash || used2 != text.size() - slash - 1) throw std::invalid_argument("junk");
    } catch (const std::exception&) {
        throw InvalidArgument("--shard " + text + ": expected I/N, e.g. 0/4");
    }
    if (s.count == 0 || s.index >= s.count) {
        throw InvalidArgument("--shard " + text + ": needs 0 <= I < N");
    }
    return s;
}

}  // namespace gmf

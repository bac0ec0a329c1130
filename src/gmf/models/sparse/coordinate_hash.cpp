// SPDX-License-Identifier: MIT
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/sparse/coordinate_hash.hpp"

namespace gmf::models::sparse {

namespace {

int key_field_bits(uint64_t range) {
    int bits = 0;
    while (range != 0) {
        ++bits;
        range >>= 1;
    }
    return bits;
}

}  // namespace

KeyPacking::KeyPacking(const std::vector<int64_t>& lo, const std::vector<int64_t>& hi)
    : lo_(lo), hi_(hi), word_(lo.size()), shift_(lo.size()) {
    if (lo.size() != hi.size() || lo.empty()) {
        throw InvalidArgument("KeyPacking: " + std::to_string(lo.size()) + " lower and " +
                              std::to_string(hi.size()) + " upper bounds");
    }
    int word = 0;
    int used = 0;
    for (size_t c = 0; c < lo.size(); ++c) {
        if (lo[c] > hi[c]) {
            throw InvalidArgument("KeyPacking: column " + std::to_string(c) + " has lo " +
                                  std::to_string(lo[c]) + " > hi " + std::to_string(hi[c]));
        }
        const int bits = key_field_bits(static_cast<uint64_t>(hi[c] - lo[c]));
        if (used + bits > 64) {
            ++word;
            used = 0;
        }
        word_[c] = word;
        shift_[c] = used;
        used += bits;
    }
    words_ = word + 1;
}

bool KeyPacking::contains(const int32_t* row) const {
    for (size_t c = 0; c < lo_.size(); ++c) {
        if (row[c] < lo_[c] || row[c] > hi_[c]) return false;
    }
    return true;
}

void KeyPacking::pack(const int32_t* row, uint64_t* key) const {
    for (int w = 0; w < words_; ++w) key[w] = 0;
    for (size_t c = 0; c < lo_.size(); ++c) {
        key[word_[c]] |= static_cast<uint64_t>(row[c] - lo_[c]) << shift_[c];
    }
}

void KeyPacking::delta(const int64_t* offset, uint64_t* out) const {
    for (int w = 0; w < words_; ++w) out[w] = 0;
    // Unsigned wrap-around is the two's-complement sum, exact per word (class comment).
    for (size_t c = 0; c < lo_.size(); ++c) {
        out[word_[c]] += static_cast<uint64_t>(offset[c]) << shift_[c];
    }
}

CoordinateHash::CoordinateHash(int words, int64_t expected_size) : words_(words) {
    if (words < 1) throw InvalidArgument("CoordinateHash: words = " + std::to_string(words));
    uint64_t capacity = 16;
    while (capacity < 2 * static_cast<uint64_t>(expected_size > 0 ? expected_size : 1)) {
        capacity <<= 1;
    }
    mask_ = capacity - 1;
    keys_.assign(capacity * static_cast<uint64_t>(words_), 0);
    values_.assign(capacity, -1);
}

int64_t CoordinateHash::insert(const uint64_t* key, int64_t value) {
    if (2 * (size_ + 1) > static_cast<int64_t>(mask_ + 1)) grow();
    const auto w = static_cast<uint64_t>(words_);
    for (uint64_t slot = hash(key) & mask_;; slot = (slot + 1) & mask_) {
        uint64_t* k = &keys_[slot * w];
        if (values_[slot] < 0) {
            for (uint64_t i = 0; i < w; ++i) k[i] = key[i];
            values_[slot] = value;
            ++size_;
            return value;
        }
        bool same = true;
        for (uint64_t i = 0; i < w && same; ++i) same = k[i] == key[i];
        if (same) return values_[slot];
    }
}

void CoordinateHash::grow() {
    std::vector<uint64_t> old_keys;
    std::vector<int64_t> old_values;
    old_keys.swap(keys_);
    old_values.swap(values_);
    const uint64_t capacity = 2 * (mask_ + 1);
    mask_ = capacity - 1;
    keys_.assign(capacity * static_cast<uint64_t>(words_), 0);
    values_.assign(capacity, -1);
    size_ = 0;
    for (size_t slot = 0; slot < old_values.size(); ++slot) {
        if (old_values[slot] >= 0) {
            insert(&old_keys[slot * static_cast<uint64_t>(words_)], old_values[slot]);
        }
    }
}

}  // namespace gmf::models::sparse

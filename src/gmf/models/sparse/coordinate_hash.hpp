// SPDX-License-Identifier: MIT
// Packed coordinate keys and the open-addressing hash behind every sparse coordinate set
// (issue 3 item 4, DGR without MinkowskiEngine).
//
// Why hand-written: the kernel map of a 6-D convolution with kernel size 3 asks the table
// M · 3^6 = 729·M times, and nearly every query misses. std::unordered_map would allocate a node
// per coordinate and hash 1 + D ints per query. Here a row [batch, x_1..x_D] is packed once into
// W 64-bit words (W = 1 for every DGR case on 3DMatch), a probe is a multiply, a load and a compare
// in a flat array, and a neighbour's key is the site's key plus a per-offset constant, so the
// inner loop never re-packs coordinates.
#pragma once

#include <cstdint>
#include <vector>

namespace gmf::models::sparse {

// Bit fields for the columns of a coordinate row: column c holds (value − lo_c) in
// bit_width(hi_c − lo_c) bits; fields are laid into 64-bit words in order and never straddle a
// word. Rows inside the box [lo, hi] get distinct keys, and for c and c + δ both inside the box,
// key(c + δ) = key(c) + delta(δ) word by word (two's complement), since no field then borrows from
// or carries into its neighbour.
class KeyPacking {
   public:
    KeyPacking() = default;
    // lo/hi: inclusive bounds per column. Throws InvalidArgument if the sizes differ or lo > hi.
    KeyPacking(const std::vector<int64_t>& lo, const std::vector<int64_t>& hi);

    int columns() const { return static_cast<int>(lo_.size()); }
    int words() const { return words_; }
    bool contains(const int32_t* row) const;
    // Requires contains(row).
    void pack(const int32_t* row, uint64_t* key) const;
    // key(c + offset) − key(c), word by word; offset has one entry per column.
    void delta(const int64_t* offset, uint64_t* out) const;

   private:
    std::vector<int64_t> lo_, hi_;
    std::vector<int> word_, shift_;
    int words_ = 0;
};

// Linear probing over packed keys of a fixed word count; values are row indices >= 0. The table
// keeps at most half of its slots full.
class CoordinateHash {
   public:
    CoordinateHash(int words, int64_t expected_size);

    // Stores key -> value unless the key is present; returns the value stored for the key (the
    // first one inserted: the "first point" rule of quantisation).
    int64_t insert(const uint64_t* key, int64_t value);
    // The value of key, or -1.
    int64_t find(const uint64_t* key) const {
        if (words_ == 1) return find1(key[0]);
        for (uint64_t slot = hash(key) & mask_;; slot = (slot + 1) & mask_) {
            const int64_t v = values_[slot];
            if (v < 0) return -1;
            const uint64_t* k = &keys_[slot * static_cast<uint64_t>(words_)];
            bool same = true;
            for (int w = 0; w < words_ && same; ++w) same = k[w] == key[w];
            if (same) return v;
        }
    }
    int64_t find1(uint64_t key) const {
        for (uint64_t slot = mix(key) & mask_;; slot = (slot + 1) & mask_) {
            const int64_t v = values_[slot];
            if (v < 0 || keys_[slot] == key) return v;
        }
    }
    int64_t size() const { return size_; }
    int words() const { return words_; }

   private:
    // splitmix64's finaliser: packed keys of neighbouring sites differ in low bits only.
    static uint64_t mix(uint64_t x) {
        x ^= x >> 30;
        x *= 0xbf58476d1ce4e5b9ULL;
        x ^= x >> 27;
        x *= 0x94d049bb133111ebULL;
        return x ^ (x >> 31);
    }
    // One word hashes as in find1, so both lookups agree.
    uint64_t hash(const uint64_t* key) const {
        if (words_ == 1) return mix(key[0]);
        uint64_t h = 0x9e3779b97f4a7c15ULL;
        for (int w = 0; w < words_; ++w) h = mix(h ^ key[w]);
        return h;
    }
    void grow();

    int words_;
    uint64_t mask_ = 0;
    int64_t size_ = 0;
    std::vector<uint64_t> keys_;   // capacity × words
    std::vector<int64_t> values_;  // capacity; -1 = empty
};

}  // namespace gmf::models::sparse

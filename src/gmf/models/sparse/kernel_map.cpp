// SPDX-License-Identifier: MIT
#include <algorithm>
#include <numeric>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/sparse/coordinate_hash.hpp"
#include "gmf/models/sparse/kernel_map.hpp"

namespace gmf::models::sparse {

namespace {

// Output rows per task of the kernel-map search: fixed, so the pair order does not depend on the
// number of threads.
constexpr int64_t kKernelMapChunk = 256;
// A search spreads over threads only from this many probes (about 5 ms on one core): on the
// shared 2-core VMs, waking a second thread for a small search cost 20-40 ms against 1 ms serial.
constexpr int64_t kParallelProbes = int64_t{1} << 20;

void require_kernel_map(bool ok, const char* what, const std::string& why) {
    if (!ok) throw InvalidArgument(std::string(what) + ": " + why);
}

struct MapTriple {
    int64_t k, in, out;
};

// One axis of a hyper-cube kernel: index i of n, odd sizes centred (coordinates.hpp).
int64_t axis_offset(int64_t n, int64_t i, int64_t step) {
    return (n % 2 == 0) ? i * step : (i - n / 2) * step;
}

// What both kernel-map searches share: the offsets as full rows (batch offset 0) and the box
// that holds every in row and every out row + offset, so that key(o + δ) = key(o) + Δ is exact
// (KeyPacking).
struct MapSearch {
    const CoordinateSet& in;
    const CoordinateSet& out;
    const KernelRegion& region;
    int cols;
    int64_t volume;
    std::vector<int64_t> offsets;  // volume × cols
    std::vector<int64_t> lo, hi;   // per column

    MapSearch(const CoordinateSet& in_, const CoordinateSet& out_, const KernelRegion& region_)
        : in(in_), out(out_), region(region_), cols(in_.columns()), volume(region_.volume()) {
        offsets.assign(static_cast<size_t>(volume * cols), 0);
        std::vector<int64_t> off_lo(static_cast<size_t>(cols), 0);
        std::vector<int64_t> off_hi(static_cast<size_t>(cols), 0);
        for (int64_t k = 0; k < volume; ++k) {
            int64_t* o = offsets.data() + k * cols;
            region.offset(k, in.tensor_stride, o + 1);
            for (int c = 1; c < cols; ++c) {
                off_lo[c] = std::min(off_lo[c], o[c]);
                off_hi[c] = std::max(off_hi[c], o[c]);
            }
        }
        std::vector<int64_t> in_lo, in_hi, out_lo, out_hi;
        in.bounds(in_lo, in_hi);
        out.bounds(out_lo, out_hi);
        lo.resize(static_cast<size_t>(cols));
        hi.resize(static_cast<size_t>(cols));
        for (int c = 0; c < cols; ++c) {
            lo[c] = std::min(in_lo[c], out_lo[c] + off_lo[c]);
            hi[c] = std::max(in_hi[c], out_hi[c] + off_hi[c]);
        }
    }
    int64_t num_chunks() const { return (out.size() + kKernelMapChunk - 1) / kKernelMapChunk; }
};

// Probe every offset of every out row in a hash of the in rows.
std::vector<std::vector<MapTriple>> search_direct(const MapSearch& s) {
    const KeyPacking packing(s.lo, s.hi);
    const int words = packing.words();
    CoordinateHash table(words, s.in.size());
    std::vector<uint64_t> key(static_cast<size_t>(words));
    for (int64_t i = 0; i < s.in.size(); ++i) {
        packing.pack(s.in.row(i), key.data());
        table.insert(key.data(), i);
    }
    std::vector<uint64_t> deltas(static_cast<size_t>(s.volume * words));
    for (int64_t k = 0; k < s.volume; ++k) {
        packing.delta(s.offsets.data() + k * s.cols, deltas.data() + k * words);
    }
    std::vector<std::vector<MapTriple>> found(static_cast<size_t>(s.num_chunks()));
    const bool parallel = s.out.size() * s.volume >= kParallelProbes;
#pragma omp parallel for schedule(dynamic) if (parallel)
    for (int64_t chunk = 0; chunk < s.num_chunks(); ++chunk) {
        std::vector<MapTriple>& local = found[static_cast<size_t>(chunk)];
        std::vector<uint64_t> base(static_cast<size_t>(words)), probe(static_cast<size_t>(words));
        const int64_t end = std::min(s.out.size(), (chunk + 1) * kKernelMapChunk);
        for (int64_t o = chunk * kKernelMapChunk; o < end; ++o) {
            packing.pack(s.out.row(o), base.data());
            if (words == 1) {
                for (int64_t k = 0; k < s.volume; ++k) {
                    const int64_t i = table.find1(base[0] + deltas[static_cast<size_t>(k)]);
                    if (i >= 0) local.push_back({k, i, o});
                }
            } else {
                for (int64_t k = 0; k < s.volume; ++k) {
                    for (int w = 0; w < words; ++w) probe[w] = base[w] + deltas[k * words + w];
                    const int64_t i = table.find(probe.data());
                    if (i >= 0) local.push_back({k, i, o});
                }
            }
        }
    }
    return found;
}

// The in rows grouped by their first 1 + h columns (batch and the first h axes), and the k^h
// offsets of those axes.
struct SplitIndex {
    int h;
    int64_t prefix_volume = 1;  // K_p, offsets of the first h axes
    KeyPacking packing;         // over columns 0..h
    CoordinateHash groups;      // prefix key -> group
    std::vector<int64_t> group_begin, group_rows;
    std::vector<uint64_t> deltas;  // K_p × words
    int64_t candidates = 0;        // rows the split search would look at

    SplitIndex(const MapSearch& s, int h_)
        : h(h_),
          packing(std::vector<int64_t>(s.lo.begin(), s.lo.begin() + h_ + 1),
                  std::vector<int64_t>(s.hi.begin(), s.hi.begin() + h_ + 1)),
          groups(packing.words(), s.in.size()) {
        const int words = packing.words();
        std::vector<uint64_t> key(static_cast<size_t>(words));
        std::vector<int64_t> group_of(static_cast<size_t>(s.in.size()));
        int64_t num_groups = 0;
        for (int64_t i = 0; i < s.in.size(); ++i) {
            packing.pack(s.in.row(i), key.data());
            const int64_t g = groups.insert(key.data(), num_groups);
            if (g == num_groups) ++num_groups;
            group_of[static_cast<size_t>(i)] = g;
        }
        group_begin.assign(static_cast<size_t>(num_groups + 1), 0);
        for (int64_t g : group_of) ++group_begin[static_cast<size_t>(g + 1)];
        std::partial_sum(group_begin.begin(), group_begin.end(), group_begin.begin());
        group_rows.resize(static_cast<size_t>(s.in.size()));
        std::vector<int64_t> next(group_begin.begin(), group_begin.end() - 1);
        for (int64_t i = 0; i < s.in.size(); ++i) {
            group_rows[static_cast<size_t>(
                next[static_cast<size_t>(group_of[static_cast<size_t>(i)])]++)] = i;
        }
        for (int d = 0; d < h; ++d) prefix_volume *= s.region.kernel_size[static_cast<size_t>(d)];
        deltas.resize(static_cast<size_t>(prefix_volume * words));
        std::vector<int64_t> off(static_cast<size_t>(h + 1), 0);
        for (int64_t kp = 0; kp < prefix_volume; ++kp) {
            int64_t r = kp;
            for (int d = 0; d < h; ++d) {
                const int64_t n = s.region.kernel_size[static_cast<size_t>(d)];
                off[static_cast<size_t>(d + 1)] =
                    axis_offset(n, r % n,
                                s.region.dilation[static_cast<size_t>(d)] *
                                    s.in.tensor_stride[static_cast<size_t>(d)]);
                r /= n;
            }
            packing.delta(off.data(), deltas.data() + kp * words);
        }
        std::vector<uint64_t> base(static_cast<size_t>(words)), probe(static_cast<size_t>(words));
        for (int64_t o = 0; o < s.out.size(); ++o) {
            packing.pack(s.out.row(o), base.data());
            for (int64_t kp = 0; kp < prefix_volume; ++kp) {
                const int64_t g = find(base.data(), kp, probe.data());
                if (g >= 0)
                    candidates += group_begin[static_cast<size_t>(g + 1)] -
                                  group_begin[static_cast<size_t>(g)];
            }
        }
    }

    int64_t find(const uint64_t* base, int64_t kp, uint64_t* probe) const {
        const int words = packing.words();
        for (int w = 0; w < words; ++w)
            probe[w] = base[w] + deltas[static_cast<size_t>(kp * words + w)];
        return groups.find(probe);
    }
};

// Probe the k^h prefix offsets; check each row of a found group on the remaining axes.
std::vector<std::vector<MapTriple>> search_split(const MapSearch& s, const SplitIndex& split) {
    const int d_total = s.in.dimension;
    const int h = split.h;
    std::vector<int64_t> step(static_cast<size_t>(d_total)), size(static_cast<size_t>(d_total));
    for (int d = 0; d < d_total; ++d) {
        size[static_cast<size_t>(d)] = s.region.kernel_size[static_cast<size_t>(d)];
        step[static_cast<size_t>(d)] =
            s.region.dilation[static_cast<size_t>(d)] * s.in.tensor_stride[static_cast<size_t>(d)];
    }
    std::vector<std::vector<MapTriple>> found(static_cast<size_t>(s.num_chunks()));
    const bool parallel = split.candidates + s.out.size() * split.prefix_volume >= kParallelProbes;
#pragma omp parallel for schedule(dynamic) if (parallel)
    for (int64_t chunk = 0; chunk < s.num_chunks(); ++chunk) {
        std::vector<MapTriple>& local = found[static_cast<size_t>(chunk)];
        const int words = split.packing.words();
        std::vector<uint64_t> base(static_cast<size_t>(words)), probe(static_cast<size_t>(words));
        const int64_t end = std::min(s.out.size(), (chunk + 1) * kKernelMapChunk);
        for (int64_t o = chunk * kKernelMapChunk; o < end; ++o) {
            const int32_t* ro = s.out.row(o);
            split.packing.pack(ro, base.data());
            for (int64_t kp = 0; kp < split.prefix_volume; ++kp) {
                const int64_t g = split.find(base.data(), kp, probe.data());
                if (g < 0) continue;
                for (int64_t p = split.group_begin[static_cast<size_t>(g)];
                     p < split.group_begin[static_cast<size_t>(g + 1)]; ++p) {
                    const int64_t i = split.group_rows[static_cast<size_t>(p)];
                    const int32_t* ri = s.in.row(i);
                    int64_t k = kp, radix = split.prefix_volume;
                    bool inside = true;
                    for (int d = h; d < d_total && inside; ++d) {
                        const int64_t n = size[static_cast<size_t>(d)];
                        const int64_t st = step[static_cast<size_t>(d)];
                        int64_t delta = static_cast<int64_t>(ri[d + 1]) - ro[d + 1];
                        if (n % 2 == 1) delta += (n / 2) * st;  // centred: shift to [0, (n-1)·st]
                        inside = delta >= 0 && delta <= (n - 1) * st && delta % st == 0;
                        k += (delta / st) * radix;
                        radix *= n;
                    }
                    if (inside) local.push_back({k, i, o});
                }
            }
        }
    }
    return found;
}

}  // namespace

KernelRegion::KernelRegion(int dimension, int64_t size, int64_t dilation_)
    : kernel_size(static_cast<size_t>(dimension), size),
      dilation(static_cast<size_t>(dimension), dilation_) {
    require_kernel_map(dimension >= 1, "KernelRegion", "dimension < 1");
    require_kernel_map(size >= 1, "KernelRegion", "kernel size " + std::to_string(size) + " < 1");
    require_kernel_map(dilation_ >= 1, "KernelRegion",
                       "dilation " + std::to_string(dilation_) + " < 1");
}

int64_t KernelRegion::volume() const {
    int64_t v = 1;
    for (int64_t k : kernel_size) v *= k;
    return v;
}

void KernelRegion::offset(int64_t k, const std::vector<int64_t>& tensor_stride,
                          int64_t* out) const {
    for (size_t d = 0; d < kernel_size.size(); ++d) {
        const int64_t n = kernel_size[d];
        const int64_t i = k % n;
        k /= n;
        const int64_t step = dilation[d] * tensor_stride[d];
        out[d] = (n % 2 == 0) ? i * step : (i - n / 2) * step;
    }
}

KernelMap kernel_map(const CoordinateSet& in, const CoordinateSet& out,
                     const KernelRegion& region) {
    require_kernel_map(
        in.dimension == out.dimension && region.dimension() == in.dimension, "kernel_map",
        "dimensions differ: in " + std::to_string(in.dimension) + ", out " +
            std::to_string(out.dimension) + ", kernel " + std::to_string(region.dimension()));
    const int64_t volume = region.volume();
    KernelMap map;
    map.volume = volume;
    map.begin.assign(static_cast<size_t>(volume + 1), 0);
    if (in.size() == 0 || out.size() == 0) return map;

    const MapSearch search(in, out, region);
    std::vector<std::vector<MapTriple>> found;
    // From 4-D on, probing all K = k^D offsets per site wastes most probes on empty cells
    // (DGR: ~1-60 neighbours of 729). The split search probes the k^h offsets of the first h
    // axes and checks the rows found there on the other axes; it is used when it touches fewer
    // rows than the direct search would probe offsets.
    const int prefix = in.dimension / 2;
    if (in.dimension >= 4) {
        const SplitIndex split(search, prefix);
        if (split.candidates < out.size() * volume) {
            found = search_split(search, split);
        } else {
            found = search_direct(search);
        }
    } else {
        found = search_direct(search);
    }

    // Group by offset, keeping chunk order and, inside a chunk, row order: out rows ascend.
    for (const auto& local : found) {
        for (const MapTriple& t : local) ++map.begin[static_cast<size_t>(t.k + 1)];
    }
    std::partial_sum(map.begin.begin(), map.begin.end(), map.begin.begin());
    map.in.resize(static_cast<size_t>(map.begin.back()));
    map.out.resize(static_cast<size_t>(map.begin.back()));
    std::vector<int64_t> next(map.begin.begin(), map.begin.end() - 1);
    for (const auto& local : found) {
        for (const MapTriple& t : local) {
            const auto p = static_cast<size_t>(next[static_cast<size_t>(t.k)]++);
            map.in[p] = t.in;
            map.out[p] = t.out;
        }
    }
    return map;
}

KernelMap swap_in_out(const KernelMap& map) {
    KernelMap swapped;
    swapped.volume = map.volume;
    swapped.begin = map.begin;
    swapped.in.resize(map.in.size());
    swapped.out.resize(map.out.size());
    std::vector<int64_t> order(map.in.size());
    std::iota(order.begin(), order.end(), 0);
    for (int64_t k = 0; k < map.volume; ++k) {
        const auto b = order.begin() + map.begin[static_cast<size_t>(k)];
        const auto e = order.begin() + map.begin[static_cast<size_t>(k + 1)];
        // For one offset, in and out determine each other, so sorting by the new out is total.
        std::sort(b, e, [&](int64_t x, int64_t y) { return map.in[x] < map.in[y]; });
    }
    for (size_t p = 0; p < order.size(); ++p) {
        swapped.in[p] = map.out[static_cast<size_t>(order[p])];
        swapped.out[p] = map.in[static_cast<size_t>(order[p])];
    }
    return swapped;
}

}  // namespace gmf::models::sparse

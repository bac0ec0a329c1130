// SPDX-License-Identifier: MIT
// Row kernels over all pairs of one correspondence set, for the memory-bounded PointDSC path:
// one row of the distance matrix, of the spatial compatibility β, and the NMS local-maximum test,
// each in O(N) memory instead of the reference's N×N tensors. They round exactly as torch's kernels
// for pairwise_distance and spatial_compatibility (geometry.hpp) do: ‖x_i − x_j‖ =
// sqrt(fma(dz, dz, fma(dy, dy, dx·dx))) on CPUs with AVX2 + FMA (torch's norm kernel fuses there),
// sqrt((dx² + dy²) + dz²) elsewhere, and β = max(1 − (d^P − d^Q)² / σ_d², 0) step by step, so a
// tiled result equals the dense one bit for bit (tests/models/nn/nonlocal_tiled_test.cpp checks it).
// Torch-free: raw float arrays only.
#pragma once

#include <cstdint>
#include <vector>

namespace gmf::models::kernels {

// One point set in structure-of-arrays form (x, y, z each [n]), as the row kernels read it.
struct PointsSoA {
    std::vector<float> x, y, z;
    int64_t size() const { return static_cast<int64_t>(x.size()); }
};

// Points [n, 3] row-major -> structure of arrays.
PointsSoA to_soa(const float* xyz, int64_t n);

// out[j] = ‖p_i − p_j‖ for every j < n.
void distance_row(const PointsSoA& p, int64_t i, float* out);

// out[j] = β_ij for every j, from the source and target sets; sigma_d2 = σ_d · σ_d in float32.
void compatibility_row(const PointsSoA& src, const PointsSoA& tgt, int64_t i, float sigma_d2,
                       float* out);

// Reusable per-thread buffers of compatibility_row_sparse (one row, n + 8 entries).
struct RowScratch {
    std::vector<float> val;
    std::vector<int32_t> col;
};

// Appends the entries of row i with β_ij > 0 (ascending j) to col/val; returns how many.
int64_t compatibility_row_sparse(const PointsSoA& src, const PointsSoA& tgt, int64_t i,
                                 float sigma_d2, RowScratch& scratch, std::vector<int32_t>& col,
                                 std::vector<float>& val);

// out[j] = ‖p_j − q_j‖ for predicted points p given as three rows px, py, pz [n] and the target
// set q: the residuals of one hypothesis, rounded as torch's norm of (p − q) over xyz.
void residual_row(const float* px, const float* py, const float* pz, const PointsSoA& q,
                  float* out);

// PointDSC's NMS test for point i: true when no j scores strictly higher within distance
// `radius` (‖p_i − p_j‖ < radius). Equals `all_j (s_i >= s_j || d_ij >= radius)` of the dense
// relation for finite scores. `scratch` holds n floats.
bool is_local_max(const PointsSoA& p, const float* scores, int64_t i, float radius, float* scratch);

}  // namespace gmf::models::kernels

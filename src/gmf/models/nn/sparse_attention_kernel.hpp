// SPDX-License-Identifier: MIT
// The exact sparse evaluation of PointDSC's compatibility-weighted attention for a block of query
// rows (tiled_attention.hpp is the tensor-level entry point). Torch-free: raw float arrays.
//
// For query o with keys j = 1..N, logits l_oj = β_oj · (q_o·k_j / √D) and
// message_o = Σ_j softmax_j(l_oj) v_j. Where β_oj = 0 the logit is exactly 0 (a finite number
// times 0), not −∞, so with S_o = {j : β_oj > 0}, S̄_o its complement and
//   m_o = max(max_{j∈S_o} l_oj, 0 if S̄_o ≠ ∅)   (the softmax max, over all N logits),
//   c_o = exp(0 − m_o) if S̄_o ≠ ∅, else 0       (the weight numerator of every j ∈ S̄_o),
//   e_oj = exp(l_oj − m_o) for j ∈ S_o,
// the dense softmax is
//   Z_o = Σ_{j∈S_o} e_oj + c_o · |S̄_o|,
//   message_o = (Σ_{j∈S_o} (e_oj − c_o) v_j + c_o · Σ_{all j} v_j) / Z_o,
// because Σ_{j∈S̄_o} c_o v_j = c_o (Σ_all v_j − Σ_{j∈S_o} v_j). Only S_o is visited: O(|S_o|·D)
// per row instead of O(N·D). Stability is the dense softmax's: every exponent is ≤ 0 (m_o is the
// max of all N logits), so e_oj, c_o ∈ [0, 1] and Z_o ≥ 1.
// Cancellation: c_o·Σ_all v_j − c_o·Σ_{S_o} v_j rounds to ~ε·c_o·N·max|v| (float32 ε, Σ_all v_j
// accumulated in float64), relative to the message ~ε·c_o·N/Z_o. For a sparse row
// (|S̄_o| ≥ N/2) Z_o ≥ c_o·N/2, so that is ≤ 2ε. A dense row (|S̄_o| < N/2) would not be bounded
// (Z_o can be ~1 with c_o = 1), so there the complement sum Σ_{j∈S̄_o} v_j is accumulated
// directly over the gaps of the row (fewer than |S_o| keys) and the weights are e_oj themselves:
//   message_o = (Σ_{j∈S_o} e_oj v_j + c_o · Σ_{j∈S̄_o} v_j) / Z_o, with no subtraction at all.
//
// Cache blocking: keys are visited in blocks of `key_block` rows of K (then of V) for all query
// rows of the block, so the block stays in L2 while it is reused.
#pragma once

#include <cstdint>
#include <vector>

namespace gmf::models::kernels {

// Rows [0, num_rows) of a β > 0 pattern in CSR form.
struct SparseRows {
    int64_t num_rows = 0;
    const int64_t* row_ptr = nullptr;  // [num_rows + 1] offsets into col/val
    const int32_t* col = nullptr;      // key indices, ascending within a row
    const float* val = nullptr;        // β_oj > 0
};

struct KeyValues {
    const float* k = nullptr;      // [n, d] row-major
    const float* v = nullptr;      // [n, d] row-major
    const float* v_sum = nullptr;  // [d] Σ_j v_j over all n keys
    int64_t n = 0;
    int64_t d = 0;
};

// Per-thread buffers, reused across calls.
struct SparseAttentionScratch {
    std::vector<float> weights;  // one per stored entry of the block
    std::vector<float> acc, row_max, row_z;
    std::vector<int64_t> cursor;
};

// Instruction set of the kernel: kBest picks AVX-512F when the CPU has it and d % 16 == 0, else
// AVX2 + FMA when d % 8 == 0, else scalar code. The others force one (tests and benchmarks);
// one the CPU or d does not support falls back to kBest.
enum class SparseAttentionIsa { kBest, kScalar, kAvx2, kAvx512 };
SparseAttentionIsa sparse_attention_best_isa(int64_t d);
bool sparse_attention_supported(SparseAttentionIsa isa, int64_t d);

// What the training backward (sparse_attention_function.hpp) reuses of a forward call, so that it
// need not recompute a logit or an exponential. Any pointer may be null (not exported).
struct SparseAttentionStats {
    float* row_max = nullptr;  // [num_rows] m_o (with the 0 of the β = 0 keys when S̄_o ≠ ∅)
    float* row_z = nullptr;    // [num_rows] Z_o
    float* row_c = nullptr;    // [num_rows] c_o (0 for a row without β = 0 keys)
    float* weights = nullptr;  // [stored entries of the block] e_oj, at entry p − row_ptr[0]
};

// out[r] = message of query row r (q [num_rows, d] row-major, out the same) under the formula
// above; `scale` = √D as float32. Single-threaded: callers run row blocks in parallel. With
// `stats` the softmax terms are exported too; the messages are bit-identical either way.
void sparse_attention_rows(const float* q, const KeyValues& kv, const SparseRows& rows, float scale,
                           int64_t key_block, float* out, SparseAttentionScratch& scratch,
                           SparseAttentionIsa isa = SparseAttentionIsa::kBest,
                           const SparseAttentionStats* stats = nullptr);

}  // namespace gmf::models::kernels

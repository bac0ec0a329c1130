// SPDX-License-Identifier: MIT
// Where a torch.save'd checkpoint keeps its weights, read without unpickling it: LibTorch 1.13's
// unpickler turns every collections.OrderedDict into None (pytorch#37213), so a reference
// checkpoint (`torch.save(model.state_dict())`, or a dict nesting one) cannot be loaded, and the
// error has to tell the user the one Python line that converts their file (models/state_dict.hpp).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gmf::models::detail {

// The container that most likely holds a checkpoint's weights.
struct WeightsLocation {
    std::vector<std::string> keys;  // dict keys from the root (empty: the root itself)
    bool ordered_dict = false;      // a collections.OrderedDict (else a plain dict)
};

// Walks the pickle opcodes of one pickle starting at `offset` (protocols 2–5, the opcodes
// torch.save emits) and returns where the weights are: the first OrderedDict reached through
// dict keys that holds tensors (else the first OrderedDict, else the first dict holding tensors).
// The OrderedDict each tensor carries for its backward hooks does not count. nullopt when no
// such container exists or an opcode is unknown. `end`, when given, gets the offset past STOP.
std::optional<WeightsLocation> locate_weights_in_pickle(std::string_view bytes,
                                                        std::size_t offset = 0,
                                                        std::size_t* end = nullptr);

// Walks the opcodes of a pickle and returns why a length-prefixed string or bytes value declares
// more bytes than follow it ("" when none does). LibTorch 1.13's unpickler reserves a string of
// the declared length before it reads (fuzz_checkpoint: 2.6 GB from a 1.3 KB file), so the reader
// checks this first. The walk stops at an opcode it does not know: LibTorch rejects the pickle
// there before reading anything after it.
std::string pickle_length_error(std::string_view pickle);

// True when the pickle runs to its STOP with one value left and no opcode ever pops an empty
// stack, crosses a MARK or reads an absent memo entry (protocols 2-5, the opcodes torch.save
// emits; any other opcode is false). LibTorch 1.13's unpickler does not check its stack: a
// crafted data.pkl made it read at address -8 (fuzz_checkpoint), so the reader checks first.
bool pickle_is_well_formed(std::string_view pickle);

// locate_weights_in_pickle on a whole torch.save file: the zip format's data.pkl (PyTorch >= 1.6)
// or the legacy format's object pickle (after its magic-number, version and sys-info pickles).
std::optional<WeightsLocation> locate_weights(std::string_view file_bytes);

// True for torch.save's pre-1.6 (non-zip) format, which LibTorch cannot read at all.
bool is_legacy_torch_save(std::string_view file_bytes);

// The keys as Python subscripts: ['state_dict']['model'].
std::string keys_string(const std::vector<std::string>& keys);

// The one-line command, for Debian's python3-torch, that re-saves the weights found at `where`
// in `path` as a plain dict of tensors in `out`, which read_tensor_dict reads.
std::string conversion_command(const std::string& path, const std::string& out,
                               const WeightsLocation& where);

}  // namespace gmf::models::detail

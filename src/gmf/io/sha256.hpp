// SPDX-License-Identifier: MIT
// SHA-256 (FIPS 180-4) through OpenSSL's EVP interface, for the integrity of checkpoints
// (training/checkpoint.hpp) and the hashes `gmf models` prints. Incremental, so that a caller
// can hash many tensors without concatenating them.
#pragma once

#include <memory>
#include <string>
#include <string_view>

namespace gmf::io {

class Sha256 {
   public:
    Sha256();
    ~Sha256();
    Sha256(const Sha256&) = delete;
    Sha256& operator=(const Sha256&) = delete;

    Sha256& update(const void* data, std::size_t size);
    Sha256& update(std::string_view bytes) { return update(bytes.data(), bytes.size()); }
    // The digest as 64 lower-case hex digits; the object cannot be updated afterwards.
    std::string hex_digest();

   private:
    struct State;
    std::unique_ptr<State> state_;
};

// The hex digest of one buffer.
std::string sha256_hex(std::string_view bytes);

}  // namespace gmf::io

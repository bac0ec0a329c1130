// SPDX-License-Identifier: MIT
#include "gmf/io/sha256.hpp"

#include <openssl/evp.h>

#include "gmf/core/error.hpp"

namespace gmf::io {

struct Sha256::State {
    EVP_MD_CTX* ctx = nullptr;
    bool done = false;
};

Sha256::Sha256() : state_(std::make_unique<State>()) {
    state_->ctx = EVP_MD_CTX_new();
    if (!state_->ctx || EVP_DigestInit_ex(state_->ctx, EVP_sha256(), nullptr) != 1) {
        EVP_MD_CTX_free(state_->ctx);
        throw Error("SHA-256: OpenSSL could not initialise a digest");
    }
}

Sha256::~Sha256() { EVP_MD_CTX_free(state_->ctx); }

Sha256& Sha256::update(const void* data, std::size_t size) {
    if (state_->done) throw Error("SHA-256: update after hex_digest");
    if (size > 0 && EVP_DigestUpdate(state_->ctx, data, size) != 1) {
        throw Error("SHA-256: OpenSSL digest update failed");
    }
    return *this;
}

std::string Sha256::hex_digest() {
    if (state_->done) throw Error("SHA-256: hex_digest called twice");
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int length = 0;
    if (EVP_DigestFinal_ex(state_->ctx, digest, &length) != 1) {
        throw Error("SHA-256: OpenSSL digest final failed");
    }
    state_->done = true;
    static constexpr char kHex[] = "0123456789abcdef";
    std::string out;
    out.reserve(2 * length);
    for (unsigned int i = 0; i < length; ++i) {
        out += kHex[digest[i] >> 4];
        out += kHex[digest[i] & 15];
    }
    return out;
}

std::string sha256_hex(std::string_view bytes) { return Sha256().update(bytes).hex_digest(); }

}  // namespace gmf::io

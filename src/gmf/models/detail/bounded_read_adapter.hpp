// SPDX-License-Identifier: MIT
// Bytes in memory as a zip source for LibTorch's PyTorchStreamReader, with every read clipped to
// the buffer. LibTorch 1.13's own MemoryReadAdapter copies whatever range miniz asks for, and a
// zip whose end record points its central directory past the end of the file makes miniz ask for
// bytes beyond the buffer (fuzz_checkpoint found it: a 65 KB heap over-read on a 1.3 KB input).
// A short read here makes miniz refuse the archive instead.
#pragma once

#include <caffe2/serialize/read_adapter_interface.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string_view>

namespace gmf::models::detail {

class BoundedReadAdapter final : public caffe2::serialize::ReadAdapterInterface {
   public:
    explicit BoundedReadAdapter(std::string_view bytes) : bytes_(bytes) {}
    std::size_t size() const override { return bytes_.size(); }
    std::size_t read(std::uint64_t pos, void* buf, std::size_t n,
                     const char* /*what*/ = "") const override {
        if (pos >= bytes_.size()) return 0;
        const std::size_t k = std::min<std::uint64_t>(n, bytes_.size() - pos);
        std::memcpy(buf, bytes_.data() + pos, k);
        return k;
    }

   private:
    std::string_view bytes_;
};

}  // namespace gmf::models::detail

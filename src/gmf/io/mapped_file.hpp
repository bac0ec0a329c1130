// SPDX-License-Identifier: MIT
// A regular file's bytes, memory-mapped read-only, for the point-cloud readers: a reader checks the
// header and every declared count against the bytes that follow it before it allocates, so a
// 40 GB sparse file or a 2 GB file that is not a PLY costs a page, not the file's size in memory
// (issue 21 item 4). The body's pages are read by the kernel as the parser reaches them and can be
// dropped again under memory pressure, so a valid large file is streamed, not copied.
//
// Nothing may read past bytes(): beyond the file's last page the process dies of SIGBUS, where a
// heap copy would have been a silent over-read (fuzz_checkpoint found LibTorch's zip reader doing
// it: models/detail/bounded_read_adapter.hpp). A file truncated by another process while it is
// mapped would fault the same way on the missing pages; the
// readers map only files they are about to parse, and this is the trade Open3D's and PCL's
// readers make in the other direction (they read into memory, the failure being bad_alloc).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string_view>

namespace gmf::io {

class MappedFile {
   public:
    // Throws IoError naming the path when it is missing, not a regular file, or unreadable.
    explicit MappedFile(const std::filesystem::path& path);
    ~MappedFile();
    MappedFile(const MappedFile&) = delete;
    MappedFile& operator=(const MappedFile&) = delete;

    std::string_view bytes() const { return {static_cast<const char*>(data_), size_}; }

   private:
    void* data_ = nullptr;  // nullptr for an empty file
    std::size_t size_ = 0;
};

}  // namespace gmf::io

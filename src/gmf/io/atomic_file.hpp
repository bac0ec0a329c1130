// SPDX-License-Identifier: MIT
// Crash-safe writes: data goes to "<path>.tmp.<pid>" in the same directory, is fsync'ed, then
// renamed over the final name, so a reader never sees a half-written file (docs/design.md: every
// write goes through here). Also the one place that reads whole files, with errors naming the path.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace gmf::io {

// Writes `bytes` to `path` atomically. Throws IoError naming the path (the temp file is removed).
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// For writers that need a real file name (e.g. a C library that opens it itself): write to
// temp_path(), then commit(). If commit() is never reached (an exception), the destructor removes
// the temp file and the final path is untouched.
class AtomicFile {
   public:
    explicit AtomicFile(std::filesystem::path final_path);
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;
    ~AtomicFile();

    const std::filesystem::path& final_path() const { return final_path_; }
    const std::filesystem::path& temp_path() const { return temp_path_; }

    // fsyncs the temp file, renames it to the final path and fsyncs the directory. Throws IoError
    // naming the final path when the temp file is missing or a system call fails.
    void commit();

   private:
    std::filesystem::path final_path_;
    std::filesystem::path temp_path_;
    bool committed_ = false;
};

// Removes "<name>.tmp.<pid>" files under `dir` (recursively when asked) whose process is gone:
// what a kill -9 or power loss during a write leaves behind. A temp file of a live process, this
// one included, is kept. Returns how many were removed; a missing `dir` is none. Called where a
// long run starts (gmf train, synth, prepare, the pair cache), not on every write.
std::size_t remove_stale_temporaries(const std::filesystem::path& dir, bool recursive = false);

// The whole content of `path`. Throws IoError naming the path when it is missing, a directory or
// unreadable.
std::string read_file(const std::filesystem::path& path);

}  // namespace gmf::io

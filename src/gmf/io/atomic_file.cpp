// SPDX-License-Identifier: MIT
#include "gmf/io/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::io {

namespace {

std::string errno_text() { return std::strerror(errno); }

// Closes a descriptor on every path out of a function.
class Fd {
   public:
    explicit Fd(int fd) : fd_(fd) {}
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    ~Fd() {
        if (fd_ >= 0) ::close(fd_);
    }
    int get() const { return fd_; }
    // Closing can report a deferred write error (NFS), so writers check it.
    int release_and_close() {
        const int rc = ::close(fd_);
        fd_ = -1;
        return rc;
    }

   private:
    int fd_;
};

void fsync_path(const std::filesystem::path& p, int flags, const std::filesystem::path& final_path,
                bool required) {
    Fd fd(::open(p.c_str(), flags | O_CLOEXEC));
    if (fd.get() < 0) {
        if (!required) return;
        throw IoError(final_path.string() + ": cannot open " + p.string() + " to sync it (" +
                      errno_text() + ")");
    }
    if (::fsync(fd.get()) != 0 && required) {
        throw IoError(final_path.string() + ": fsync failed (" + errno_text() + ")");
    }
}

}  // namespace

AtomicFile::AtomicFile(std::filesystem::path final_path) : final_path_(std::move(final_path)) {
    temp_path_ = final_path_;
    temp_path_ += ".tmp." + std::to_string(::getpid());
}

AtomicFile::~AtomicFile() {
    if (!committed_) {
        std::error_code ec;
        std::filesystem::remove(temp_path_, ec);  // best effort: a destructor must not throw
    }
}

void AtomicFile::commit() {
    if (committed_) return;
    fsync_path(temp_path_, O_RDONLY, final_path_, /*required=*/true);
    if (std::rename(temp_path_.c_str(), final_path_.c_str()) != 0) {
        throw IoError(final_path_.string() + ": cannot rename " + temp_path_.string() +
                      " onto it (" + errno_text() + ")");
    }
    committed_ = true;
    // The rename is durable only once the directory entry is on disk; failure here is not worth
    // an error because the data itself is already safe and visible.
    std::filesystem::path dir = final_path_.parent_path();
    if (dir.empty()) dir = ".";
    fsync_path(dir, O_RDONLY | O_DIRECTORY, final_path_, /*required=*/false);
}

void write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
    AtomicFile file(path);
    {
        Fd fd(::open(file.temp_path().c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
        if (fd.get() < 0) {
            throw IoError(path.string() + ": cannot create " + file.temp_path().string() + " (" +
                          errno_text() + ")");
        }
        std::size_t done = 0;
        while (done < bytes.size()) {
            const ssize_t n = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
            if (n < 0) {
                if (errno == EINTR) continue;
                throw IoError(path.string() + ": write failed after " + std::to_string(done) +
                              " of " + std::to_string(bytes.size()) + " bytes (" + errno_text() +
                              ")");
            }
            done += static_cast<std::size_t>(n);
        }
        if (::fsync(fd.get()) != 0) {
            throw IoError(path.string() + ": fsync failed (" + errno_text() + ")");
        }
        if (fd.release_and_close() != 0) {
            throw IoError(path.string() + ": close failed (" + errno_text() + ")");
        }
    }
    file.commit();
}

namespace {

// The pid of "<name>.tmp.<pid>", or -1.
long temp_owner(const std::string& name) {
    const auto at = name.rfind(".tmp.");
    if (at == std::string::npos || at == 0 || at + 5 >= name.size()) return -1;
    long pid = 0;
    for (std::size_t i = at + 5; i < name.size(); ++i) {
        if (name[i] < '0' || name[i] > '9' || pid > 100000000) return -1;
        pid = pid * 10 + (name[i] - '0');
    }
    return pid > 0 ? pid : -1;
}

bool process_is_gone(long pid) { return ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH; }

template <class Iterator>
std::size_t remove_stale_in(Iterator it) {
    std::size_t removed = 0;
    std::error_code ec;
    for (const Iterator end; it != end; it.increment(ec)) {
        if (ec) break;
        const auto& entry = *it;
        std::error_code type_ec;
        if (!entry.is_regular_file(type_ec)) continue;
        const long pid = temp_owner(entry.path().filename().string());
        if (pid < 0 || pid == static_cast<long>(::getpid()) || !process_is_gone(pid)) continue;
        std::error_code rm_ec;
        if (std::filesystem::remove(entry.path(), rm_ec)) ++removed;
    }
    return removed;
}

}  // namespace

std::size_t remove_stale_temporaries(const std::filesystem::path& dir, bool recursive) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) return 0;
    if (recursive) {
        return remove_stale_in(std::filesystem::recursive_directory_iterator(
            dir, std::filesystem::directory_options::skip_permission_denied, ec));
    }
    return remove_stale_in(std::filesystem::directory_iterator(
        dir, std::filesystem::directory_options::skip_permission_denied, ec));
}

std::string read_file(const std::filesystem::path& path) {
    Fd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
    if (fd.get() < 0) throw IoError(path.string() + ": cannot open (" + errno_text() + ")");
    struct stat st {};
    if (::fstat(fd.get(), &st) != 0) {
        throw IoError(path.string() + ": cannot stat (" + errno_text() + ")");
    }
    if (!S_ISREG(st.st_mode)) throw IoError(path.string() + ": not a regular file");
    std::string out;
    try {
        out.reserve(static_cast<std::size_t>(st.st_size));
    } catch (const std::bad_alloc&) {
        throw IoError(path.string() + ": its " + std::to_string(st.st_size) +
                      " bytes do not fit in memory");
    }
    char buf[1 << 16];
    for (;;) {
        const ssize_t n = ::read(fd.get(), buf, sizeof buf);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw IoError(path.string() + ": read failed (" + errno_text() + ")");
        }
        if (n == 0) break;
        out.append(buf, static_cast<std::size_t>(n));
    }
    return out;
}

}  // namespace gmf::io

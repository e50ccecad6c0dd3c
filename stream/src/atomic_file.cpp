// tetstream — atomic outputs, scratch files, the signal clean-up and the
// job's file checks; see atomic_file.h.
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/dataset.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <random>

#include "tetstream/stream/tets_file.h"

namespace tetstream {
namespace {

// The registry of uncommitted temporaries that the signal handler removes.
// Fixed slots of fixed size, claimed and released with atomics: the handler
// may run at any moment on any thread, and may call only async-signal-safe
// functions (unlink, _exit), so it reads plain bytes, never a container.
constexpr int kSlots = 1024;  // a .pvtu's pieces wait uncommitted together
constexpr std::size_t kPathBytes = 1024;
enum SlotState : int { kFree = 0, kFilling = 1, kArmed = 2 };
struct Slot {
    std::atomic<int> state{kFree};
    char path[kPathBytes];
};
Slot g_slots[kSlots];

int claim_slot(const std::string& path) {
    if (path.size() >= kPathBytes) throw IoError(path + ": path too long");
    for (int i = 0; i < kSlots; ++i) {
        int expected = kFree;
        if (g_slots[i].state.compare_exchange_strong(expected, kFilling)) {
            std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
            g_slots[i].state.store(kArmed);
            return i;
        }
    }
    throw IoError(path + ": more than " + std::to_string(kSlots) + " outputs open at once");
}

void release_slot(int slot) {
    if (slot >= 0) g_slots[slot].state.store(kFree);
}

extern "C" void remove_temporaries_and_exit(int signal_number) {
    for (Slot& s : g_slots)
        if (s.state.load() == kArmed) ::unlink(s.path);
    ::_exit(128 + signal_number);
}

/// A name no other run picks: the target's, hidden, with 64 random bits,
/// in the target's directory.
std::string temporary_name(const std::string& target) {
    static thread_local std::mt19937_64 rng{std::random_device{}() ^ (std::uint64_t(::getpid()) << 32)};
    const auto slash = target.find_last_of('/');
    const std::string dir = slash == std::string::npos ? std::string() : target.substr(0, slash + 1);
    char suffix[24];
    std::snprintf(suffix, sizeof suffix, ".%016llx", static_cast<unsigned long long>(rng()));
    return dir + "." + target.substr(dir.size()) + suffix + ".tmp";
}

/// Opens a new file exclusively (never through a link, never an existing
/// file), retrying on the rare name collision. With `slot`, each name is
/// registered for the signal handler before the file exists, so that a
/// signal between the creation and the registration cannot leave it behind.
int create_exclusive(const std::string& target, std::string& name, int access = O_WRONLY, int* slot = nullptr) {
    for (int attempt = 0; attempt < 16; ++attempt) {
        name = temporary_name(target);
        if (slot) *slot = claim_slot(name);
        const int fd = ::open(name.c_str(), access | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
        if (fd >= 0) return fd;
        const int error = errno;
        if (slot) {
            release_slot(*slot);
            *slot = -1;
        }
        if (error != EEXIST)
            throw IoError(target + ": cannot create a file in " + directory_of(target) + ": " + std::strerror(error));
    }
    throw IoError(target + ": cannot find a free temporary name in " + directory_of(target));
}

struct stat stat_or_throw(const std::string& path, const char* role) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) throw IoError(path + ": cannot read the " + role + ": " + std::strerror(errno));
    return st;
}

const char* kind_of(mode_t mode) {
    if (S_ISDIR(mode)) return "a directory";
    if (S_ISFIFO(mode)) return "a FIFO";
    if (S_ISCHR(mode)) return "a character device";
    if (S_ISBLK(mode)) return "a block device";
    if (S_ISSOCK(mode)) return "a socket";
    return "not a regular file";
}

}  // namespace

std::string directory_of(const std::string& path) {
    const auto slash = path.find_last_of('/');
    if (slash == std::string::npos) return ".";
    if (slash == 0) return "/";
    return path.substr(0, slash);
}

// ---------------------------------------------------------------------------

AtomicOutputFile::AtomicOutputFile(std::string target) : target_(std::move(target)) {
    if (target_.empty()) throw IoError("the output file name is empty");
    const int fd = create_exclusive(target_, temporary_, O_WRONLY, &slot_);
    // Held until the file is renamed or the process ends, however it ends:
    // remove_abandoned_temporaries() tells a live writer's temporary from a
    // killed one's by it. A file system without locks makes this a no-op.
    (void)::flock(fd, LOCK_EX | LOCK_NB);
    file_ = ::fdopen(fd, "wb");
    if (!file_) {
        ::close(fd);
        discard();
        throw IoError(target_ + ": cannot open a stream: " + std::strerror(errno));
    }
}

AtomicOutputFile::~AtomicOutputFile() {
    if (!committed_) discard();
}

void AtomicOutputFile::discard() noexcept {
    if (file_) std::fclose(file_);
    file_ = nullptr;
    ::unlink(temporary_.c_str());
    release_slot(slot_);
    slot_ = -1;
}

void AtomicOutputFile::write(const void* data, std::size_t n) {
    if (!file_) throw IoError(target_ + ": write after the file was closed");
    if (n && std::fwrite(data, 1, n, file_) != n)
        throw IoError(target_ + ": write failed at byte " + std::to_string(bytes_) +
                      " (disk full?): " + std::strerror(errno));
    bytes_ += n;
}

void AtomicOutputFile::close_for_path_writer() {
    if (!file_) return;
    const int rc = std::fclose(file_);
    file_ = nullptr;
    if (rc != 0) throw IoError(target_ + ": close failed: " + std::strerror(errno));
}

void AtomicOutputFile::commit() {
    if (committed_) throw IoError(target_ + ": committed twice");
    try {
        if (file_) {
            if (std::ferror(file_)) throw IoError(target_ + ": an earlier write failed");
            if (std::fflush(file_) != 0)
                throw IoError(target_ + ": flush failed (disk full?): " + std::strerror(errno));
            if (::fsync(::fileno(file_)) != 0) throw IoError(target_ + ": fsync failed: " + std::strerror(errno));
            // Renamed while still open, so still locked: no clean-up of
            // abandoned temporaries can take it for one in between.
            if (::rename(temporary_.c_str(), target_.c_str()) != 0)
                throw IoError(target_ + ": cannot rename " + temporary_ + " to it: " + std::strerror(errno));
            committed_ = true;
            const int rc = std::fclose(file_);
            file_ = nullptr;
            if (rc != 0) throw IoError(target_ + ": close failed after the rename: " + std::strerror(errno));
        } else {
            // Written by path (close_for_path_writer): make it durable too.
            const int fd = ::open(temporary_.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
            if (fd < 0 || ::fsync(fd) != 0) {
                const std::string why = std::strerror(errno);
                if (fd >= 0) ::close(fd);
                throw IoError(target_ + ": fsync failed: " + why);
            }
            ::close(fd);
            if (::rename(temporary_.c_str(), target_.c_str()) != 0)
                throw IoError(target_ + ": cannot rename " + temporary_ + " to it: " + std::strerror(errno));
        }
    } catch (...) {
        if (!committed_) discard();
        release_slot(slot_);
        slot_ = -1;
        throw;
    }
    committed_ = true;
    release_slot(slot_);
    slot_ = -1;
}

std::string temporary_target_name(const std::string& file_name) {
    // ".NAME." then 16 hexadecimal digits then ".tmp": temporary_name's pattern.
    constexpr std::size_t kSuffix = 1 + 16 + 4;
    const std::size_t n = file_name.size();
    if (n <= 1 + kSuffix || file_name[0] != '.' || file_name[n - kSuffix] != '.' ||
        file_name.compare(n - 4, 4, ".tmp") != 0 ||
        file_name.find_first_not_of("0123456789abcdef", n - kSuffix + 1) != n - 4)
        return {};
    return file_name.substr(1, n - 1 - kSuffix);
}

std::uint64_t remove_abandoned_temporaries(const std::string& target) {
    const std::string dir = directory_of(target);
    const std::string name = target.substr(target.find_last_of('/') == std::string::npos ? 0 : target.find_last_of('/') + 1);
    std::uint64_t removed = 0;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
        const std::string file = entry.path().filename().string();
        if (temporary_target_name(file) != name) continue;
        const std::string path = entry.path().string();
        const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
        if (fd < 0) continue;
        if (::flock(fd, LOCK_EX | LOCK_NB) == 0 && ::unlink(path.c_str()) == 0) ++removed;
        ::close(fd);
    }
    return removed;
}

// ---------------------------------------------------------------------------

ScratchFile::ScratchFile(const std::string& directory, std::string label) : label_(std::move(label)) {
    std::string name;
    const int fd = create_exclusive(directory + "/scratch", name, O_RDWR);
    ::unlink(name.c_str());
    file_ = ::fdopen(fd, "w+b");
    if (!file_) {
        ::close(fd);
        throw IoError(label_ + ": cannot open a scratch file in " + directory + ": " + std::strerror(errno));
    }
}

ScratchFile::~ScratchFile() {
    if (file_) std::fclose(file_);
}

void ScratchFile::write_at(const void* data, std::size_t bytes, std::uint64_t offset) {
    transfer(const_cast<void*>(data), bytes, offset, true);
}

void ScratchFile::read_at(void* data, std::size_t bytes, std::uint64_t offset) {
    transfer(data, bytes, offset, false);
}

void ScratchFile::transfer(void* data, std::size_t bytes, std::uint64_t offset, bool writing) {
    const int fd = ::fileno(file_);
    auto* p = static_cast<char*>(data);
    auto at = static_cast<off_t>(offset);
    while (bytes) {
        const ssize_t done = writing ? ::pwrite(fd, p, bytes, at) : ::pread(fd, p, bytes, at);
        if (done <= 0)
            throw IoError(label_ + (writing ? ": write failed (disk full?): " : ": read failed: ") +
                          std::strerror(done < 0 ? errno : EIO));
        p += done;
        at += done;
        bytes -= std::size_t(done);
    }
}

// ---------------------------------------------------------------------------

void remove_temporaries_on_signals() {
    struct sigaction action {};
    action.sa_handler = remove_temporaries_and_exit;
    sigemptyset(&action.sa_mask);
    for (int s : {SIGTERM, SIGINT, SIGHUP})
        sigaddset(&action.sa_mask, s);
    for (int s : {SIGTERM, SIGINT, SIGHUP})
        ::sigaction(s, &action, nullptr);
}

void check_job_files(const JobFiles& files) {
    struct Seen {
        std::string path;
        dev_t device;
        ino_t inode;
        const char* role;
    };
    std::vector<Seen> seen;
    auto same_as_seen = [&](const std::string& path, const struct stat& st, const char* role) {
        for (const Seen& s : seen)
            if (s.device == st.st_dev && s.inode == st.st_ino)
                throw IoError(path + ": the " + role + " is the same file as the " + s.role + " " + s.path +
                              ": refusing to overwrite it");
        seen.push_back({path, st.st_dev, st.st_ino, role});
    };
    std::vector<Seen> dataset_inputs;
    for (const std::string& in : files.inputs) {
        if (in.empty()) throw IoError("the input file name is empty");
        const struct stat st = stat_or_throw(in, "input");
        // A directory is a dataset's (dataset.h) if it has a manifest.
        struct stat manifest {};
        if (S_ISDIR(st.st_mode) && ::stat(manifest_path(in).c_str(), &manifest) == 0) {
            dataset_inputs.push_back({in, st.st_dev, st.st_ino, "input"});
        } else if (S_ISDIR(st.st_mode)) {
            throw IoError(in + ": the input is a directory without a dataset.json: not a dataset");
        } else if (!S_ISREG(st.st_mode)) {
            throw IoError(in + ": the input is " + kind_of(st.st_mode) + ", not a regular file");
        }
        same_as_seen(in, st, "input");
    }
    std::vector<std::string> absent;
    for (const std::string& out : files.outputs) {
        if (out.empty()) throw IoError("the output file name is empty");
        if (out.back() == '/') throw IoError(out + ": the output names a directory");
        struct stat st {};
        if (::stat(out.c_str(), &st) == 0) {
            if (!S_ISREG(st.st_mode))
                throw IoError(out + ": the output exists and is " + kind_of(st.st_mode) +
                              ": refusing to replace it with a regular file");
            same_as_seen(out, st, "output");
        } else {
            if (errno != ENOENT) throw IoError(out + ": cannot check the output: " + std::strerror(errno));
            std::error_code ec;
            const std::string canonical = std::filesystem::weakly_canonical(std::filesystem::absolute(out), ec).string();
            for (const std::string& a : absent)
                if (a == canonical) throw IoError(out + ": named as two outputs");
            absent.push_back(canonical);
        }
        const std::string dir = directory_of(out);
        const struct stat dst = stat_or_throw(dir, "output's directory");
        if (!S_ISDIR(dst.st_mode)) throw IoError(out + ": " + dir + " is not a directory");
        for (const Seen& d : dataset_inputs)
            if (d.device == dst.st_dev && d.inode == dst.st_ino)
                throw IoError(out + ": the output would be written inside the input dataset " + d.path +
                              ": write it elsewhere");
        if (::access(dir.c_str(), W_OK | X_OK) != 0)
            throw IoError(out + ": cannot write in the directory " + dir + ": " + std::strerror(errno));
    }
}

}  // namespace tetstream

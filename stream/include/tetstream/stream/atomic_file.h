// tetstream — outputs that appear under their final name only when complete.
//
// Every file tetstream writes goes through AtomicOutputFile: the bytes go to
// a temporary file in the target's directory with a unique name, created
// with O_CREAT | O_EXCL | O_NOFOLLOW (so it is never another run's file, nor
// a file a planted symbolic link points to), every write and the final
// fsync and close are checked, and only then is it renamed over the target
// (atomic on POSIX file systems). A temporary that is not committed is
// removed: by the destructor on an error, and by the handler that
// remove_temporaries_on_signals() installs on SIGTERM, SIGINT or SIGHUP.
// SIGKILL cannot be caught: it leaves the temporary, never a file under the
// final name. Two runs writing the same target each write their own
// temporary; the last to finish wins, and the target is always one complete
// file.
//
// ScratchFile is the same for files that are never renamed (the export's
// spools): created the same way and unlinked at once, so nothing is left
// behind whatever stops the process.
//
// check_job_files() is the check every job runs before any work: inputs are
// regular files, outputs are regular files or absent, in writable
// directories, and no output is an input or another output (compared by
// device and inode, so links and other spellings of a path are caught).
//
// Thread safety: one AtomicOutputFile per thread at a time; the registry
// that the signal handler reads is lock-free and shared.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace tetstream {

class AtomicOutputFile {
public:
    /// Creates the temporary beside `target`. Throws IoError naming the
    /// target when the directory is missing or not writable.
    explicit AtomicOutputFile(std::string target);
    ~AtomicOutputFile();
    AtomicOutputFile(const AtomicOutputFile&) = delete;
    AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

    /// Appends bytes; throws IoError (disk full, quota) naming the target.
    void write(const void* data, std::size_t n);
    /// The stream writes go through (buffered); write() uses it too.
    std::FILE* stream() { return file_; }
    /// Checks the stream, flushes, fsyncs, closes and renames over the
    /// target. Throws IoError; the temporary is then removed.
    void commit();
    /// For writers that cannot take a stream (OpenVDB opens by name): close
    /// the stream so that the temporary can be written by path, then commit.
    void close_for_path_writer();

    const std::string& target() const { return target_; }
    const std::string& temporary() const { return temporary_; }
    std::uint64_t bytes() const { return bytes_; }

private:
    void discard() noexcept;
    std::string target_, temporary_;
    std::FILE* file_ = nullptr;
    int slot_ = -1;
    std::uint64_t bytes_ = 0;
    bool committed_ = false;
};

/// A temporary file for scratch data in `directory`, unlinked as soon as it
/// is created: it vanishes when closed or when the process ends, however.
class ScratchFile {
public:
    /// `label` names it in messages (the output it serves).
    ScratchFile(const std::string& directory, std::string label);
    ~ScratchFile();
    ScratchFile(const ScratchFile&) = delete;
    ScratchFile& operator=(const ScratchFile&) = delete;
    std::FILE* stream() { return file_; }
    const std::string& label() const { return label_; }
    /// `bytes` bytes at byte `offset`, written or read whole by the file
    /// descriptor (pwrite, pread: apart from the stream's buffer, which the
    /// caller flushes first where it wrote through it); an IoError naming
    /// the label otherwise, a read past the end included.
    void write_at(const void* data, std::size_t bytes, std::uint64_t offset);
    void read_at(void* data, std::size_t bytes, std::uint64_t offset);

private:
    void transfer(void* data, std::size_t bytes, std::uint64_t offset, bool writing);
    std::string label_;
    std::FILE* file_ = nullptr;
};

/// Installs handlers for SIGTERM, SIGINT and SIGHUP that remove every
/// uncommitted AtomicOutputFile temporary and end the process with exit
/// status 128 + the signal's number. Call once, from the program's main.
void remove_temporaries_on_signals();

/// What a job reads and writes, for check_job_files.
struct JobFiles {
    std::vector<std::string> inputs;   ///< must exist and be regular files
    std::vector<std::string> outputs;  ///< regular files or absent; never an input or each other
};

/// Throws IoError, naming the file and what is wrong, unless every input is
/// a regular file (not a FIFO, device, directory or socket), every output is
/// a regular file or absent with its directory writable, and no two of them
/// are the same file (by device and inode, or by path for absent outputs).
void check_job_files(const JobFiles& files);

/// Removes the temporaries that writers of `target` left when they were
/// killed (SIGKILL, a node lost): each live writer holds an flock(2) on its
/// temporary until it is renamed, so a temporary that can be locked is
/// abandoned. Returns how many were removed. A resumed job calls it before
/// writing a target again, so that killed runs do not fill the disk.
std::uint64_t remove_abandoned_temporaries(const std::string& target);

/// The file name an AtomicOutputFile temporary named `file_name` (a name
/// without its directory: ".NAME.<16 hexadecimal digits>.tmp") is written
/// for, NAME; empty if `file_name` is not such a temporary.
std::string temporary_target_name(const std::string& file_name);

/// The directory part of `path` ("." for a bare name).
std::string directory_of(const std::string& path);

}  // namespace tetstream

// tetstream CLI — progress lines on stderr, the command line's ProgressCallback.
#pragma once

#include <cstdio>

#include "tetstream/stream/progress.h"

namespace tetstream::cli {

/// "refine: 14/27 chunks (51.9%), 428.0 MB written, 2.4 s", or the note.
inline void print_progress(const ProgressUpdate& u) {
    const int task = static_cast<int>(u.task.size());
    if (!u.note.empty()) {
        std::fprintf(stderr, "%.*s: %.*s\n", task, u.task.data(), static_cast<int>(u.note.size()), u.note.data());
        return;
    }
    char written[48] = "";
    if (u.bytes_written) std::snprintf(written, sizeof written, ", %.1f MB written", double(u.bytes_written) * 1e-6);
    if (u.total == 0) {  // a total not known in advance (units handed out as the job goes)
        std::fprintf(stderr, "%.*s: %llu chunks%s, %.1f s\n", task, u.task.data(),
                     static_cast<unsigned long long>(u.done), written, u.seconds);
        return;
    }
    std::fprintf(stderr, "%.*s: %llu/%llu chunks (%.1f%%)%s, %.1f s\n", task, u.task.data(),
                 static_cast<unsigned long long>(u.done), static_cast<unsigned long long>(u.total),
                 u.total ? 100.0 * double(u.done) / double(u.total) : 100.0, written, u.seconds);
}

/// The callback for a command: silent with --quiet.
inline ProgressCallback progress_unless(bool quiet) { return quiet ? ProgressCallback{} : ProgressCallback{print_progress}; }

}  // namespace tetstream::cli

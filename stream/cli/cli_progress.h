// tetstream CLI — progress lines on stderr, the command line's ProgressCallback.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <memory>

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

/// Seconds between lines when stderr is not a terminal.
inline constexpr double kLogProgressSeconds = 60.0;

/// The callback for a command: silent with --quiet; on a terminal a line
/// at every update (every two seconds); into a file or a pipe (a batch
/// job's log) a line a minute and the last, so that a day-long job logs a
/// few thousand lines, not forty thousand.
inline ProgressCallback progress_unless(bool quiet) {
    if (quiet) return {};
    if (::isatty(2)) return print_progress;
    auto last = std::make_shared<double>(-kLogProgressSeconds);
    return [last](const ProgressUpdate& u) {
        if (!u.last && u.note.empty() && u.seconds - *last < kLogProgressSeconds) return;
        *last = u.seconds;
        print_progress(u);
    };
}

}  // namespace tetstream::cli

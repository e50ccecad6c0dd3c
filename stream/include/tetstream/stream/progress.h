// tetstream — progress of a long job, handed to the caller.
//
// Library code prints nothing. A job that runs long reports through the
// ProgressCallback its options carry (empty: silent), and the caller
// decides what to show: the command line prints a line on stderr
// (stream/cli/cli_progress.h), a GUI might move a bar, a batch driver log.
//
// A ProgressThrottle makes the calls: none in the first two seconds (short
// runs report nothing), then at most one every two seconds, and a last one
// (`last` set) when the job ends, if any was made before it. It is used
// from one thread at a time (a pipeline's serial stage), so the callback is
// never called concurrently by one job.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

namespace tetstream {

struct ProgressUpdate {
    std::string_view task;  ///< "refine", "verify", "export", "import", "gen box"
    std::uint64_t done = 0;
    std::uint64_t total = 0;          ///< chunks (done of total)
    std::uint64_t bytes_written = 0;  ///< 0: the job writes nothing, or not yet
    double seconds = 0.0;             ///< since the job started
    bool last = false;                ///< the job's final update
    std::string_view note;            ///< non-empty: a message instead of a count (a phase that ended)
};

using ProgressCallback = std::function<void(const ProgressUpdate&)>;

/// Rate-limited updates of one task to a callback, which it holds by
/// reference: the callback must outlive the throttle.
class ProgressThrottle {
public:
    ProgressThrottle(const ProgressCallback& callback, std::string task, std::uint64_t total)
        : callback_(callback), task_(std::move(task)), total_(total), start_(Clock::now()), last_(start_) {}

    /// n more done; bytes written so far.
    void advance(std::uint64_t n, std::uint64_t bytes) {
        done_ += n;
        if (!callback_) return;
        const auto now = Clock::now();
        if (now - start_ < kQuiet || now - last_ < kQuiet) return;
        last_ = now;
        report(now, bytes, false, {});
        reported_ = true;
    }

    /// The last update, if any was made.
    void finish(std::uint64_t bytes) {
        if (callback_ && reported_) report(Clock::now(), bytes, true, {});
    }

    /// A message for a phase that took longer than the quiet period.
    void note(std::string_view message, double phase_seconds) {
        if (callback_ && phase_seconds > std::chrono::duration<double>(kQuiet).count())
            report(Clock::now(), 0, false, message);
    }

private:
    using Clock = std::chrono::steady_clock;
    static constexpr std::chrono::seconds kQuiet{2};
    void report(Clock::time_point now, std::uint64_t bytes, bool last, std::string_view note) const {
        ProgressUpdate u;
        u.task = task_;
        u.done = done_;
        u.total = total_;
        u.bytes_written = bytes;
        u.seconds = std::chrono::duration<double>(now - start_).count();
        u.last = last;
        u.note = note;
        callback_(u);
    }
    const ProgressCallback& callback_;
    std::string task_;
    std::uint64_t total_;
    std::uint64_t done_ = 0;
    Clock::time_point start_, last_;
    bool reported_ = false;
};

}  // namespace tetstream

// tetstream — progress lines on stderr for long commands.
//
// Silent for the first two seconds (short runs print nothing), then a line
// every two seconds: done/total, percentage, bytes written (if given),
// elapsed time.
// Used from one thread at a time (a pipeline's serial stage).
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace tetstream {

class ProgressReporter {
public:
    ProgressReporter(bool enabled, std::string what, std::uint64_t total)
        : enabled_(enabled), what_(std::move(what)), total_(total), start_(Clock::now()), last_(start_) {}

    void advance(std::uint64_t n, std::uint64_t bytes) {
        done_ += n;
        if (!enabled_) return;
        const auto now = Clock::now();
        if (now - start_ < std::chrono::seconds(2) || now - last_ < std::chrono::seconds(2)) return;
        last_ = now;
        print(now, bytes);
        printed_ = true;
    }

    /// Prints a last line if any line was printed.
    void finish(std::uint64_t bytes) {
        if (enabled_ && printed_) print(Clock::now(), bytes);
    }

private:
    using Clock = std::chrono::steady_clock;
    void print(Clock::time_point now, std::uint64_t bytes) const {
        const double seconds = std::chrono::duration<double>(now - start_).count();
        char written[48] = "";
        if (bytes) std::snprintf(written, sizeof written, ", %.1f MB written", double(bytes) * 1e-6);
        std::fprintf(stderr, "%s: %llu/%llu chunks (%.1f%%)%s, %.1f s\n", what_.c_str(),
                     static_cast<unsigned long long>(done_), static_cast<unsigned long long>(total_),
                     total_ ? 100.0 * double(done_) / double(total_) : 100.0, written, seconds);
    }
    bool enabled_;
    std::string what_;
    std::uint64_t total_;
    std::uint64_t done_ = 0;
    Clock::time_point start_, last_;
    bool printed_ = false;
};

}  // namespace tetstream

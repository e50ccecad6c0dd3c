// tetstream demo: the built-in main job until the streaming pipeline lands.
#pragma once

#include <cstdint>

namespace tetstream::cli {

struct DemoOptions {
    std::uint32_t cells = 40;
    double jitter = 0.1;
    std::uint64_t seed = 1;
    double min_length = 0.005;
    std::uint32_t max_level = 30;
};

/// Refines the jittered Kuhn box around the built-in sphere, prints what it
/// did; returns the process exit code (non-zero if a check fails).
int run_demo(const DemoOptions& options);

}  // namespace tetstream::cli

// tetstream demo: the main job on a built-in default, end to end.
#pragma once

#include <cstdint>
#include <string>

namespace tetstream::cli {

struct DemoOptions {
    std::uint32_t cells = 40;
    double jitter = 0.1;
    std::uint64_t seed = 1;
    double min_length = 0.005;
    std::uint32_t max_level = 30;
    std::string directory = "tetstream-demo";
    unsigned threads = 0;
    std::string report;  ///< non-empty: a JSON report of each step (report_json.h)
};

/// Generates a jittered Kuhn box (.tets), builds a sphere level set in
/// memory, refines the box toward it with the streaming pipeline (`surface`
/// criterion), verifies the leaves against the box, exports them to .vtu and
/// prints what each step did. Returns the exit code
/// (non-zero if verification fails).
int run_demo(const DemoOptions& options);

}  // namespace tetstream::cli

// tetstream — the out-of-core refinement job: .tets in, .tets out.
//
// A tbb::parallel_pipeline in the shape of oneTBB's text-filter example:
//   1. serial in order: read input chunk k (validated by TetsReader);
//   2. parallel: sample each chunk vertex once, refine every tetrahedron
//      depth-first (TetRefiner), collect leaves into bounded pieces;
//   3. serial in order: write the chunk's last piece, count, report progress.
// At most `tokens` chunks are in flight. A piece that fills up in stage 2 is
// written at once (TetsWriter is thread safe), so one input tetrahedron that
// explodes into 10^8 leaves streams out in pieces of `piece_bytes` and is
// never buffered whole: peak memory is bounded by the settings, not by the
// mesh or the refinement.
//
// Determinism: each input chunk is refined by one task, in order, with
// decisions that are functions of edges alone, so its pieces (source chunk,
// sequence) have the same content whatever the thread count; the file's
// index lists them in that canonical order and the content digest is a sum
// over pieces (tets_file.h). Refining chunk ranges separately gives files
// whose digests add up to the digest of the whole run.
//
// Errors: an inverted input tetrahedron, a malformed chunk, or a leaf that
// is inverted or degenerate (every piece is checked before it is written,
// is_sound_tetrahedron) stops the job with an error naming the file, chunk
// and tetrahedron; the output's temporary is removed (AtomicOutputFile),
// nothing under the final name is touched.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tetstream/core/refine.h"
#include "tetstream/stream/progress.h"
#include "tetstream/stream/tets_file.h"

namespace tetstream {

class GridSet;

/// Without split rules: the analytic sphere of the core benchmark.
struct SphereCriterionOptions {
    Vec3 center{0.5, 0.5, 0.5};
    double radius = 0.3;
};

struct RefineJobOptions {
    std::string input;
    std::string output;
    unsigned threads = 0;  ///< 0: all hardware threads; more than the machine has runs on all of them
    std::uint64_t first_chunk = 0;
    std::uint64_t end_chunk = ~std::uint64_t(0);  ///< clipped to the input's chunk count
    RefineLimits limits;
    SphereCriterionOptions sphere;
    /// Grid criteria: "FILE.vdb[:NAME]" files to load, "NAME[:VALUE][@GRID]"
    /// rules (field_criterion.h), OR-combined. With rules, the sphere is not used.
    std::vector<std::string> grid_files;
    std::vector<std::string> split_rules;
    std::shared_ptr<const GridSet> grids;  ///< grids made in memory, searched with the loaded ones
    std::uint64_t piece_bytes = 8u << 20;  ///< flush threshold of an output piece
    unsigned tokens_per_thread = 2;        ///< chunks in flight per thread
    ProgressCallback progress;  ///< empty: silent (progress.h)
    std::string generator;                 ///< recorded in the output header
};

struct RefineJobResult {
    RefineCounters counters;
    TetsSummary output;
    std::uint64_t input_chunks = 0;
    std::uint64_t input_tets = 0;
    std::uint64_t output_bytes = 0;
    std::uint64_t flushed_pieces = 0;  ///< pieces written before their chunk finished (explosions)
    unsigned threads = 0;            ///< run on: the request, at most the machine's hardware threads
    unsigned threads_requested = 0;  ///< 0: all
    unsigned tokens = 0;
    double seconds = 0.0;              ///< the pipeline, from the first chunk read to the output complete
    double prepare_seconds = 0.0;    ///< loading grids, laying out bricks, before the pipeline
    std::uint64_t grid_samples = 0;  ///< with grid criteria
};

/// A half-open range of chunks.
struct ChunkRange {
    std::uint64_t first = 0;
    std::uint64_t end = 0;
};

/// Parses "A:B", A and B decimal chunk numbers with B > A: nothing else (no
/// sign, no space, no base prefix, no exponent, no third field). Throws
/// SettingError saying what is expected.
ChunkRange parse_chunk_range(const std::string& text);

/// Runs the job. Throws FormatError, IoError, RefineError (with file, chunk
/// and tetrahedron in the message) or SettingError.
RefineJobResult run_refine_job(const RefineJobOptions& options);

}  // namespace tetstream

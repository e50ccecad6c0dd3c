// tetstream — the out-of-core refinement job: .tets in, .tets out, with the
// built-in criteria (grid rules, or the analytic sphere).
//
// Two steps, so that the costly one is done once:
//   prepare_refine_job  picks the criterion and builds it: grids loaded and
//                       checked (grid_set.h), rules planned, bricks and band
//                       exteriors laid out (field_criterion.h), the output's
//                       attributes named. Nothing here reads the input mesh.
//   run_refine_job      streams input chunks through the pipeline
//                       (refine_stream.h) into an output file written
//                       atomically (TetsWriter: the final name appears only
//                       when the file is complete).
// A PreparedRefineJob is read-only while it runs: shards of one job (chunk
// ranges) and reruns take the same object, in turn or at the same time, and
// pay for the preparation once. Refining chunk ranges separately gives files
// whose digests add up to the digest of the whole run.
//
// Errors: an inverted input tetrahedron, a malformed chunk, or an unsound
// leaf stops the job with an error naming the file, chunk and tetrahedron;
// the output's temporary is removed (AtomicOutputFile), nothing under the
// final name is touched.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tetstream/core/refine.h"
#include "tetstream/stream/refine_stream.h"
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
    /// The same leaves either way (breadth_first.h); not part of a
    /// dataset's job, so shards may differ in it.
    Traversal traversal = Traversal::depth_first;
    BreadthFirstSettings breadth_first;
    SphereCriterionOptions sphere;
    /// Grid criteria: "FILE.vdb[:NAME]" files to load, "NAME[:VALUE][@GRID]"
    /// rules (field_criterion.h), OR-combined. With rules, the sphere is not
    /// used. The rules "inner[@GRID]" and "marks[@GRID]" are not edge
    /// rules: they find the levels of the crossing and surface rules (on
    /// GRID, if named) inside faces and tetrahedra whose edges miss them.
    /// "inner" adds Fig. 4's face and inner points there
    /// (core/inner_points.h; depth-first only); "marks" marks the edges of
    /// such leaves for splitting, in rounds over the whole input made when
    /// the job is prepared (core/edge_marks.h). Not both.
    std::vector<std::string> grid_files;
    std::vector<std::string> split_rules;
    std::shared_ptr<const GridSet> grids;  ///< grids made in memory, searched with the loaded ones
    std::uint64_t piece_bytes = 8u << 20;  ///< flush threshold of an output piece
    unsigned tokens_per_thread = 2;        ///< chunks in flight per thread
    ProgressCallback progress;             ///< empty: silent (progress.h)
    std::string generator;                 ///< recorded in the output header
};

struct RefineJobResult {
    RefineCounters counters;
    TetsSummary output;
    std::uint64_t input_chunks = 0;
    std::uint64_t input_tets = 0;
    std::uint64_t output_bytes = 0;
    std::uint64_t flushed_pieces = 0;  ///< pieces written before their chunk finished (explosions)
    unsigned threads = 0;              ///< run on: the request, at most the machine's hardware threads
    unsigned threads_requested = 0;    ///< 0: all
    unsigned tokens = 0;
    double seconds = 0.0;            ///< the pipeline, from the first chunk read to the output complete
    double prepare_seconds = 0.0;    ///< preparing the job (prepare_refine_job), before the pipeline
    std::uint64_t grid_samples = 0;  ///< with grid criteria
    InnerPointCounters inner_points;  ///< with the rule "inner"
};

class FieldCriterion;
struct FieldPlan;
class AnalyticSphereCriterion;

/// A refinement job made ready to run (see above). Movable, not copyable.
class PreparedRefineJob {
public:
    /// What the job does, in the words of its options, for reports.
    struct Description {
        bool grid_rules = false;                  ///< else the analytic sphere
        std::vector<std::string> split_rules;     ///< as given
        std::vector<std::string> grid_files;      ///< as given
        std::vector<std::string> attribute_names; ///< of the leaves' vertices
        SphereCriterionOptions sphere;            ///< without grid rules
        RefineLimits limits;
        double grid_read_seconds = 0.0;    ///< of prepare_seconds: grid files read and checked
        double grid_layout_seconds = 0.0;  ///< of prepare_seconds: bricks and band exteriors laid out
        /// With the rule "marks": derived edge marks (core/edge_marks.h),
        /// made in prepare_refine_job by rounds over the whole input.
        unsigned mark_rounds = 0;        ///< rounds run, the last adding none
        std::uint64_t marked_edges = 0;  ///< edges marked
        std::uint64_t mark_samples = 0;  ///< grid samples of the rounds (criterion and tests)
        double mark_seconds = 0.0;       ///< of prepare_seconds
    };

    PreparedRefineJob(PreparedRefineJob&&) noexcept;
    PreparedRefineJob& operator=(PreparedRefineJob&&) noexcept;
    ~PreparedRefineJob();

    const RefineJobOptions& options() const { return options_; }
    const Description& description() const { return description_; }
    /// The output's header: kind leaves, the attributes named.
    const TetsHeader& header() const { return header_; }
    /// The leaves' attributes for `input`: those the job samples, then the
    /// input's attributes of other names, carried (copied at the input's
    /// vertices, interpolated linearly at the new ones: fields the mesh
    /// brought, and values a previous job sampled of grids this one does
    /// not read). Throws SettingError past kMaxVertexAttributes.
    struct AttributeLayout {
        std::vector<std::string> names;
        std::vector<std::uint32_t> carried;  ///< input attribute of each name after the sampled ones
    };
    AttributeLayout attribute_layout(const TetsReader& input) const;
    /// The header of the leaves of `input`: header(), with the input's tags
    /// (a tagged input's leaves are tagged, tets_file.h) and the attributes
    /// of attribute_layout.
    TetsHeader header_for(const TetsReader& input) const;
    double prepare_seconds() const { return prepare_seconds_; }
    /// The criterion's prototype, for a caller that streams it itself
    /// (refine_stream): exactly one of the two is non-null.
    const FieldCriterion* field_criterion() const { return field_.get(); }
    const AnalyticSphereCriterion* sphere_criterion() const { return sphere_.get(); }
    /// With the split rule "inner[@GRID]": a factory of Fig. 4's face and
    /// volume tests (grid_inner_points.h), one a worker; else empty.
    const std::function<std::unique_ptr<InnerPointTest>()>& inner_points() const { return inner_points_; }

private:
    friend PreparedRefineJob prepare_refine_job(const RefineJobOptions&);
    PreparedRefineJob();
    RefineJobOptions options_;
    Description description_;
    TetsHeader header_;
    double prepare_seconds_ = 0.0;
    std::shared_ptr<const GridSet> grids_;  ///< the criterion reads them: kept at one address
    std::unique_ptr<FieldPlan> plan_;
    std::unique_ptr<FieldCriterion> field_;
    std::unique_ptr<AnalyticSphereCriterion> sphere_;
    std::function<std::unique_ptr<InnerPointTest>()> inner_points_;
};

/// Parses "A:B", A and B decimal chunk numbers with B > A: nothing else (no
/// sign, no space, no base prefix, no exponent, no third field). Throws
/// SettingError saying what is expected.
ChunkRange parse_chunk_range(const std::string& text);

/// Prepares the job of `options` (its input and output are not opened).
/// Throws GridError (a grid or rule that does not fit) or SettingError.
PreparedRefineJob prepare_refine_job(const RefineJobOptions& options);

/// Runs a prepared job on input chunks `chunks` of options().input, and of
/// them the work blocks `blocks` (work_blocks.h), into `output`. Runs over
/// disjoint ranges write disjoint pieces whose digests add up to the whole
/// run's. Throws FormatError, IoError, RefineError (with file, chunk and
/// tetrahedron in the message) or SettingError.
RefineJobResult run_refine_job(const PreparedRefineJob& job, const std::string& output, ChunkRange chunks,
                               BlockRange blocks = {});

/// The pipeline's settings of a prepared job (threads, limits, attributes,
/// piece size, tokens, progress), for a caller that streams it into a sink
/// of its own (a dataset's, dataset_job.h); the range settings are left
/// at "everything".
StreamSettings stream_settings(const PreparedRefineJob& job);
/// The same for refining `input`: its attributes carried (attribute_layout).
StreamSettings stream_settings(const PreparedRefineJob& job, const TetsReader& input);

/// A job's result from its pipeline's (counters, threads, seconds; the
/// output's summary and bytes are the caller's to fill).
RefineJobResult job_result(const PreparedRefineJob& job, const StreamResult& s);

/// prepare_refine_job, then run_refine_job on the options' output and chunk range.
RefineJobResult run_refine_job(const RefineJobOptions& options);

}  // namespace tetstream

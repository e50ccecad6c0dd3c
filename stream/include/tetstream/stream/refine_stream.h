// tetstream — streaming refinement: any edge criterion over a .tets file, in
// bounded memory, into any sink of pieces.
//
// The pipeline of the refine job (refine_job.h), open to any criterion that
// drives TetRefiner (core/criterion.h: EdgeCriterion, and optionally
// SamplingCriterion, EdgeValueCriterion, TetrahedronSettlingCriterion) and
// any sink of leaf pieces (PieceSink: a TetsWriter, or a caller's own). A
// tbb::parallel_pipeline in the shape of oneTBB's text-filter example:
//   1. serial in order: read input chunk k (validated by TetsReader);
//   2. parallel, over items of at most blocks_per_item work blocks of a
//      chunk (work_blocks.h): sample each vertex the item uses once (a
//      sampling criterion), refine every tetrahedron of its blocks
//      depth-first, collect leaves into bounded pieces
//      (PieceBuilder), a new one at every block, check every leaf
//      (is_sound_tetrahedron), hand each piece to the sink from the worker
//      (so encoding runs on every core);
//   3. serial in order: count, report progress.
// At most `tokens` items are in flight (and as many chunks, plus one). A piece that fills up in stage 2 is
// handed over at once, so one input tetrahedron that
// explodes into 10^8 leaves streams out in pieces of `piece_bytes` and is
// never buffered whole: peak memory is bounded by the settings (about 2.5
// times tokens x piece_bytes, refused past half the machine), not by the
// mesh or the refinement.
//
// Determinism: each work block is refined by one task, in order, with
// decisions that are functions of edges alone, and its pieces start at the
// block, so a piece (source chunk, sequence) has the same content
// whatever the thread count and whatever range of blocks or chunks is
// refined. A sink that orders pieces by (source chunk, sequence), as
// TetsWriter's index does, sees the same file for any thread count; runs
// over disjoint ranges write disjoint pieces of that file.
//
// Contracts:
// - The criterion is copied once per thread (each copy owns its mutable
//   state: accessors, caches); the prototype is not used concurrently.
// - The sink's append_chunk(const ChunkData&) is called from several
//   threads at once (stage 2 flushes full pieces) and must be thread safe;
//   a piece is valid only during the call. TetsWriter is such a sink. The
//   pipeline calls it through one virtual call a piece (detail::AnySink),
//   so it is compiled once for each criterion, whatever the sinks; the
//   library's two criteria are compiled in the library
//   (stream/src/refine_stream_instances.cpp).
// - Errors (a malformed chunk, an inverted input tetrahedron, an unsound
//   leaf) stop the pipeline and propagate as the library's exceptions
//   (core/error.h), naming the input, chunk and tetrahedron; pieces already
//   handed to the sink stay there, and the caller discards them (TetsWriter
//   removes its temporary unless finished: atomic_file.h).
//
//   TetsReader in("box.tets");
//   TetsHeader h;
//   h.kind = TetsKind::leaves;
//   TetsWriter out("leaves.tets", h);
//   const StreamResult r = refine_stream(in, MyCriterion{}, out, StreamSettings{});
//   out.finish(in.chunk_count());
#pragma once

#include <concepts>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tetstream/core/breadth_first.h"
#include "tetstream/core/edge_marks.h"
#include "tetstream/core/inner_points.h"
#include "tetstream/core/refine.h"
#include "tetstream/stream/progress.h"
#include "tetstream/stream/tets_file.h"
#include "tetstream/stream/work_blocks.h"

namespace tetstream {

/// A half-open range of chunks.
struct ChunkRange {
    std::uint64_t first = 0;
    std::uint64_t end = ~std::uint64_t(0);  ///< clipped to the input's chunk count
};

struct StreamSettings {
    unsigned threads = 0;  ///< 0: all hardware threads; more than the machine has runs on all of them
    ChunkRange chunks;     ///< input chunks to refine
    BlockRange blocks;     ///< and of them, the work blocks (work_blocks.h) to refine
    /// If not empty, the work blocks to refine instead of `blocks`: ranges
    /// in increasing order, disjoint (a dataset's units, dataset.h).
    std::vector<BlockRange> block_ranges;
    /// If set, the work blocks to refine come from here instead, one range
    /// at a time: the serial input stage calls it for the next range when it
    /// has issued the last one's items (so the pipeline never drains
    /// between ranges), until it returns false. A dataset's units handed out
    /// by an MPI coordinator arrive this way (dataset_job.h). The chunk and
    /// block settings above are then not used.
    std::function<bool(BlockRange&)> next_blocks;
    /// A pipeline item is at most this many blocks of one chunk (the chunk
    /// is read once for all its items): a mesh of few large chunks still
    /// keeps every thread busy. Pieces do not depend on it.
    std::uint64_t blocks_per_item = 16;
    RefineLimits limits;
    /// How each work block's tetrahedra are refined (breadth_first.h): the
    /// same leaves and pieces either way; breadth-first decides each
    /// distinct edge of a block once, in a tree of at most
    /// breadth_first.max_elements elements a thread.
    Traversal traversal = Traversal::depth_first;
    BreadthFirstSettings breadth_first;
    /// If set, Fig. 4's face and inner points (core/inner_points.h): each
    /// worker makes its own test with it, and a leaf the test splits is
    /// split around a face or inner point and refined again. Depth-first
    /// only.
    std::function<std::unique_ptr<InnerPointTest>()> inner_points;
    /// If set, a round of derived edge marks (core/edge_marks.h): each
    /// worker makes its own test with it and tests every leaf (mark_leaf);
    /// the edges of those that fire come back in StreamResult::marked_edges.
    /// Not with inner_points.
    std::function<std::unique_ptr<InnerPointTest>()> leaf_marks;
    /// Vertex attributes in the leaves: those the criterion samples (its
    /// sample() writes attributes[0..n)), then those carried from the input
    /// (below); the sink's header must agree.
    std::uint32_t attribute_count = 0;
    /// The input attribute each of the last carried_attributes.size() of
    /// the leaves' attributes is copied from at the input's vertices (then
    /// interpolated linearly at every new vertex, make_midpoint): fields
    /// the input carries that the criterion does not sample.
    std::vector<std::uint32_t> carried_attributes;
    std::uint64_t piece_bytes = 8u << 20;  ///< flush threshold of a piece, at least 64 KiB
    unsigned tokens_per_thread = 2;        ///< chunks in flight per thread
    ProgressCallback progress;             ///< empty: silent
};

struct StreamResult {
    RefineCounters counters;
    std::uint64_t input_chunks = 0;  ///< chunks read: those of the range that hold its blocks (a whole run: all;
                                     ///< with next_blocks, a chunk read again for a later range counts again)
    std::uint64_t input_tets = 0;
    std::uint64_t input_blocks = 0;  ///< work blocks refined (work_blocks.h)
    std::uint64_t flushed_pieces = 0;  ///< pieces handed over before their block finished (explosions)
    unsigned threads = 0;              ///< run on: the request, at most the machine's hardware threads
    unsigned threads_requested = 0;    ///< 0: all
    unsigned tokens = 0;
    double seconds = 0.0;             ///< from the first chunk read to the last piece handed over
    std::uint64_t criterion_samples = 0;  ///< the copies' samples() summed, for a criterion that counts them
    InnerPointCounters inner_points;      ///< face and inner points made (with StreamSettings::inner_points)
    std::vector<MarkedEdge> marked_edges;  ///< with StreamSettings::leaf_marks: in no order, with repeats
};

/// A sink of leaf pieces (see the contracts above).
template <class S>
concept PieceSink = requires(S& s, const ChunkData& piece) { s.append_chunk(piece); };

/// A sink that is also told when a work block is complete: block_done(b),
/// b numbered over the file, is called once for each block refined, after
/// the block's last piece was handed over, from the worker that refined it
/// (so concurrently, in any order). A dataset's sink (dataset.h) finishes a
/// unit's file when its last block is done.
template <class S>
concept BlockAwareSink = PieceSink<S> && requires(S& s, std::uint64_t block) { s.block_done(block); };

/// Refines input chunks settings.chunks of `input` with copies of
/// `criterion`, handing every leaf to `sink` in pieces. Throws SettingError
/// for settings out of range (before any work), and the errors above.
template <EdgeCriterion Criterion, PieceSink Sink>
    requires std::copy_constructible<Criterion>
StreamResult refine_stream(TetsReader& input, const Criterion& criterion, Sink& sink, const StreamSettings& settings);

}  // namespace tetstream

#include "tetstream/stream/detail/refine_stream_impl.h"

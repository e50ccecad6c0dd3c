// tetstream — the implementation of refine_stream (refine_stream.h).
#pragma once

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "tetstream/stream/detail/item_pool.h"
#include "tetstream/stream/detail/run_pipeline.h"
#include "tetstream/stream/detail/tsan_handoff.h"
#include "tetstream/stream/piece_builder.h"

namespace tetstream::detail {

/// A pipeline item: blocks [first_block, end_block) of a chunk, counted from
/// the chunk's first (none: an empty chunk of a whole run, read and counted).
struct StreamItem {
    std::uint64_t chunk = 0;
    std::uint64_t first_block = 0, end_block = 0;
    bool last_of_chunk = false;
};

/// Threads and tokens for the settings, checked against the machine, and
/// the items to refine, in file order.
struct StreamPlan {
    unsigned threads = 0;
    unsigned tokens = 0;
    std::vector<StreamItem> items;
    std::uint64_t chunks = 0;  ///< chunks the items are of
};
StreamPlan plan_stream(const StreamSettings& settings, const WorkBlocks& blocks, const std::string& input);

/// The items of one more range (StreamSettings::next_blocks), checked
/// against the file's blocks.
std::vector<StreamItem> items_of_range(const BlockRange& range, const WorkBlocks& blocks, std::uint64_t per_item,
                                       const std::string& input);

/// An unsound leaf, with the input, chunk and tetrahedron it came from in
/// its message (the engine's own errors get those where they are caught).
class LeafRejected : public RefineError {
public:
    using RefineError::RefineError;
};

/// Every leaf of a piece is checked before it leaves the pipeline: an
/// inverted or degenerate leaf throws LeafRejected naming it (the shape rule,
/// docs/algorithm.md, is there so that none is ever made; this is the
/// guarantee that none passes unseen).
void check_leaves(const ChunkData& piece, const std::string& input);

/// The pipeline's view of its sink: one virtual call a piece and one a
/// work block, so that the pipeline is compiled once for each criterion
/// rather than for each criterion and sink (under the sanitizers, minutes
/// of the build).
class AnySink {
public:
    virtual void append_chunk(const ChunkData& piece) = 0;
    virtual void block_done(std::uint64_t block) = 0;
    virtual std::uint64_t bytes_written() const = 0;  ///< for progress; 0 if the sink does not say

protected:
    ~AnySink() = default;
};

template <PieceSink Sink>
class SinkOf final : public AnySink {
public:
    explicit SinkOf(Sink& sink) : sink_(sink) {}
    void append_chunk(const ChunkData& piece) override { sink_.append_chunk(piece); }
    void block_done(std::uint64_t block) override {
        if constexpr (BlockAwareSink<Sink>) sink_.block_done(block);
    }
    std::uint64_t bytes_written() const override {
        if constexpr (requires { sink_.bytes_written(); })
            return sink_.bytes_written();
        else
            return 0;
    }

private:
    Sink& sink_;
};

/// refine_stream behind its sink's AnySink.
template <EdgeCriterion Criterion>
requires std::copy_constructible<Criterion> StreamResult refine_stream_any(TetsReader& input,
                                                                           const Criterion& prototype, AnySink& sink,
                                                                           const StreamSettings& s);

/// One item in flight: its chunk (shared with the chunk's other items) and
/// the piece being filled. Reused.
struct StreamWork {
    StreamWork(std::uint32_t attributes, std::uint64_t piece_bytes) : builder(attributes, piece_bytes) {}
    StreamItem item;
    std::uint64_t chunk_start = 0;  ///< the chunk's first block, numbered over the file
    std::shared_ptr<const ChunkData> input;
    PieceBuilder builder;
    std::uint64_t sequence = 0;
    std::uint64_t flushed = 0;
};

/// Per-thread engine state: refiner (with its edge cache), criterion (with
/// its accessors), and the item's corners, each sampled once: `stamp` says
/// for which item a corner was (a vertex that two items use is sampled by
/// each, to the same values).
template <class Criterion>
struct StreamWorker {
    StreamWorker(const StreamSettings& s, const Criterion& prototype) : refiner(s.limits), criterion(prototype) {
        carried = s.carried_attributes;
        carried_first = s.attribute_count - s.carried_attributes.size();
        if (s.traversal == Traversal::breadth_first) breadth_first.emplace(s.limits, s.breadth_first);
        if (s.inner_points) {
            inner_test = s.inner_points();
            inner_refiner.emplace(s.limits);
        }
        if (s.leaf_marks) mark_test = s.leaf_marks();
    }
    std::vector<std::uint32_t> carried;  ///< StreamSettings::carried_attributes
    std::size_t carried_first = 0;       ///< the leaves' slot of the first
    TetRefiner refiner;
    std::optional<BreadthFirstRefiner> breadth_first;  ///< with Traversal::breadth_first
    std::unique_ptr<InnerPointTest> inner_test;        ///< with StreamSettings::inner_points
    std::optional<InnerPointRefiner> inner_refiner;
    std::unique_ptr<InnerPointTest> mark_test;  ///< with StreamSettings::leaf_marks
    std::vector<MarkedEdge> marked;             ///< the edges its leaves marked
    Criterion criterion;
    std::vector<Vertex> corners;
    std::vector<std::uint64_t> stamp;
    std::uint64_t items = 0;
};

/// The leaf sink: into the piece, handing it (checked) to the sink when full.
struct FlushingSink {
    StreamWork& work;
    AnySink& sink;
    const std::string& input;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        work.builder(a, b, c, d);
        if (work.builder.full()) {
            check_leaves(work.builder.piece(), input);
            sink.append_chunk(work.builder.piece());
            work.builder.reset(work.item.chunk, ++work.sequence);
            ++work.flushed;
        }
    }
};

/// The leaf sink of a round of marks: each leaf tested, then kept.
template <class Leaves>
struct MarkingSink {
    Leaves& leaves;
    InnerPointTest& test;
    std::vector<MarkedEdge>& marked;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        InnerPointTestRef ref{&test};
        mark_leaf(ref, a, b, c, d, marked);
        leaves(a, b, c, d);
    }
};

/// The input's attributes at their places among the leaves': slots
/// first.., the others zero for the criterion to sample.
inline void carry_attributes(const Vertex& input, const std::vector<std::uint32_t>& carried, std::size_t first,
                             Vertex& corner) {
    corner.attributes = {};
    for (std::size_t i = 0; i < carried.size(); ++i)
        corner.attributes[first + i] = input.attributes[carried[i]];
}

/// The corners of the item's tetrahedra [first, end), copied from its chunk
/// and sampled (a sampling criterion), once each.
template <class Criterion>
void sample_corners(const ChunkData& chunk, std::size_t first, std::size_t end, StreamWorker<Criterion>& worker) {
    if (worker.corners.size() < chunk.vertices.size()) {
        worker.corners.resize(chunk.vertices.size());
        worker.stamp.resize(chunk.vertices.size(), 0);
    }
    const std::uint64_t item = ++worker.items;
    for (std::size_t t = first; t < end; ++t)
        for (const std::uint32_t v : chunk.tets[t].v) {
            if (worker.stamp[v] == item) continue;
            worker.stamp[v] = item;
            worker.corners[v] = chunk.vertices[v];
            if (!worker.carried.empty())
                carry_attributes(chunk.vertices[v], worker.carried, worker.carried_first, worker.corners[v]);
            if constexpr (SamplingCriterion<Criterion>) worker.criterion.sample(worker.corners[v]);
        }
}

/// The builder's origin: tetrahedron t of the chunk, with the tags its
/// leaves inherit where the input is tagged (every chunk of a tagged file
/// that holds tetrahedra has an origin table).
inline void set_origin(PieceBuilder& builder, const ChunkData& chunk, std::size_t t) {
    if (chunk.origins.empty()) {
        builder.set_origin(static_cast<std::uint32_t>(t));
        return;
    }
    const OriginTags tags = tags_of(chunk, t);
    builder.set_origin(static_cast<std::uint32_t>(t), &tags);
}

inline RefineError tetrahedron_error(const std::string& input, std::uint64_t chunk, std::size_t t,
                                     const RefineError& e) {
    return RefineError(input + ": chunk " + std::to_string(chunk) + ", tetrahedron " + std::to_string(t) + ": " +
                       e.what());
}

/// Tetrahedra [first, end) of a chunk (one work block), breadth-first:
/// the same leaves, in the same order, as refining each in turn.
template <class Criterion, class Leaves>
void refine_block_breadth_first(StreamWork& w, StreamWorker<Criterion>& worker, const ChunkData& chunk,
                                std::size_t first, std::size_t end, Leaves& leaves, const std::string& input) {
    try {
        worker.breadth_first->refine(
            worker.corners.data(), end - first,
            [&](std::size_t i) -> const std::array<std::uint32_t, 4>& { return chunk.tets[first + i].v; },
            worker.criterion, leaves, [&](std::size_t i) { set_origin(w.builder, chunk, first + i); }, corners_sampled);
    } catch (const LeafRejected&) {
        throw;
    } catch (const BatchInputError& e) {
        throw tetrahedron_error(input, w.item.chunk, first + e.input(), e);
    } catch (const RefineError& e) {
        // Past the budget, from the depth-first engine below an element.
        throw RefineError(input + ": chunk " + std::to_string(w.item.chunk) + ", tetrahedra " + std::to_string(first) +
                          " to " + std::to_string(end - 1) + ": " + e.what());
    }
}

/// refine_item's blocks, their leaves into `leaves`.
template <class Criterion, class Leaves>
void refine_item_blocks(StreamWork& w, StreamWorker<Criterion>& worker, AnySink& sink, const std::string& input,
                        Leaves& leaves) {
    const ChunkData& chunk = *w.input;
    const std::size_t tets = chunk.tets.size();
    for (std::uint64_t block = w.item.first_block; block < w.item.end_block; ++block) {
        w.sequence = piece_sequence(block, 0);
        w.builder.reset(w.item.chunk, w.sequence);
        const std::size_t end = std::min<std::size_t>(tets, (block + 1) * kWorkBlockTets);
        if (worker.breadth_first)
            refine_block_breadth_first(w, worker, chunk, block * kWorkBlockTets, end, leaves, input);
        else
            for (std::size_t t = block * kWorkBlockTets; t < end; ++t) {
                set_origin(w.builder, chunk, t);
                try {
                    if (worker.inner_refiner) {
                        InnerPointTestRef inner{worker.inner_test.get()};
                        worker.inner_refiner->refine(worker.corners.data(), chunk.tets[t].v, worker.criterion, inner,
                                                     leaves, corners_sampled);
                    } else {
                        worker.refiner.refine(worker.corners.data(), chunk.tets[t].v, worker.criterion, leaves,
                                              corners_sampled);
                    }
                } catch (const LeafRejected&) {
                    throw;  // named already; its tetrahedron may be an earlier one of the piece
                } catch (const RefineError& e) {
                    throw tetrahedron_error(input, w.item.chunk, t, e);
                }
            }
        // The block's last piece, handed over here too: encoding and
        // checksums run on every worker, and the sink's index restores the
        // order.
        check_leaves(w.builder.piece(), input);
        if (!w.builder.empty()) sink.append_chunk(w.builder.piece());
        sink.block_done(w.chunk_start + block);
    }
}

/// Stage 2 for one item: sample its corners, refine each tetrahedron of
/// its blocks, a new piece at each block.
template <class Criterion>
void refine_item(StreamWork& w, StreamWorker<Criterion>& worker, AnySink& sink, const std::string& input) {
    w.flushed = 0;
    const ChunkData& chunk = *w.input;
    const std::size_t tets = chunk.tets.size();
    sample_corners(chunk, std::min<std::size_t>(tets, w.item.first_block * kWorkBlockTets),
                   std::min<std::size_t>(tets, w.item.end_block * kWorkBlockTets), worker);
    FlushingSink flushing{w, sink, input};
    if (worker.mark_test) {
        MarkingSink<FlushingSink> marking{flushing, *worker.mark_test, worker.marked};
        refine_item_blocks(w, worker, sink, input, marking);
    } else {
        refine_item_blocks(w, worker, sink, input, flushing);
    }
}

/// The tetrahedra of blocks [first, end) of a chunk of `tets`.
inline std::uint64_t tets_in_blocks(std::uint64_t tets, std::uint64_t first, std::uint64_t end) {
    return std::min(tets, end * kWorkBlockTets) - std::min(tets, first * kWorkBlockTets);
}

}  // namespace tetstream::detail

namespace tetstream {

template <EdgeCriterion Criterion, PieceSink Sink>
requires std::copy_constructible<Criterion> StreamResult refine_stream(TetsReader& input, const Criterion& criterion,
                                                                       Sink& sink, const StreamSettings& settings) {
    detail::SinkOf<Sink> any(sink);
    return detail::refine_stream_any(input, criterion, any, settings);
}

template <EdgeCriterion Criterion>
requires std::copy_constructible<Criterion> StreamResult detail::refine_stream_any(TetsReader& input,
                                                                                   const Criterion& prototype,
                                                                                   AnySink& sink,
                                                                                   const StreamSettings& s) {
    const auto start = std::chrono::steady_clock::now();
    const WorkBlocks blocks(input.index());
    StreamPlan plan = plan_stream(s, blocks, input.path());
    StreamResult result;
    result.threads = plan.threads;
    result.threads_requested = s.threads;
    result.tokens = plan.tokens;
    // One StreamWork per token (item_pool.h), taken in the first stage and
    // given back in the last.
    std::mutex chunk_pool_mutex;
    std::vector<std::unique_ptr<ChunkData>> free_chunks;  // declared first: the items' chunks return here
    ItemPool<StreamWork> work_pool(plan.tokens,
                                   [&] { return std::make_unique<StreamWork>(s.attribute_count, s.piece_bytes); });
    // Chunks in flight, shared by their items; each goes back to the free
    // list (its buffers kept) when its last item lets it go.
    auto take_chunk = [&] {
        std::unique_ptr<ChunkData> c;
        {
            std::lock_guard lock(chunk_pool_mutex);
            if (!free_chunks.empty()) {
                c = std::move(free_chunks.back());
                free_chunks.pop_back();
            }
        }
        if (!c) c = std::make_unique<ChunkData>();
        return std::shared_ptr<ChunkData>(c.release(), [&](ChunkData* done) {
            std::lock_guard lock(chunk_pool_mutex);
            free_chunks.emplace_back(done);
        });
    };
    // After the pipeline: the workers' last returns of chunks ordered before
    // the free list is destroyed here.
    auto join_chunks = [&] { std::lock_guard lock(chunk_pool_mutex); };
    tbb::enumerable_thread_specific<StreamWorker<Criterion>> workers(
        [&] { return StreamWorker<Criterion>(s, prototype); });
    ProgressThrottle progress(s.progress, "refine", plan.chunks);

    std::size_t next = 0;
    std::shared_ptr<ChunkData> current;  // the chunk the next item may be of
    std::uint64_t current_chunk = 0;
    // Hand-off tokens for ThreadSanitizer (tsan_handoff.h): &next for the
    // input stage's state, &result for the output stage's, each StreamWork
    // for the item it carries.
    TETSTREAM_HANDOFF_RELEASE(&next);
    TETSTREAM_HANDOFF_RELEASE(&result);
    auto read_stage = [&](tbb::flow_control& fc) -> StreamWork* {
        TETSTREAM_HANDOFF_ACQUIRE(&kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(&next);
        BlockRange more;
        while (next == plan.items.size() && s.next_blocks && s.next_blocks(more)) {
            plan.items = items_of_range(more, blocks, s.blocks_per_item, input.path());
            next = 0;
        }
        if (next == plan.items.size()) {
            current.reset();
            fc.stop();
            TETSTREAM_HANDOFF_RELEASE(&next);
            return nullptr;
        }
        StreamWork* const w = work_pool.take();
        w->item = plan.items[next++];
        w->chunk_start = blocks.first_of_chunk(w->item.chunk);
        if (!current || current_chunk != w->item.chunk) {
            current.reset();
            current = take_chunk();
            current_chunk = w->item.chunk;
            input.read_chunk(current_chunk, *current);
        }
        w->input = current;
        if (w->item.last_of_chunk) current.reset();
        TETSTREAM_HANDOFF_RELEASE(&next);
        TETSTREAM_HANDOFF_RELEASE(w);
        return w;
    };
    auto refine_stage = [&](StreamWork* w) -> StreamWork* {
        TETSTREAM_HANDOFF_ACQUIRE(&kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(w);
        StreamWorker<Criterion>& worker = workers.local();
        // On an error the item never reaches the last stage: hand it (and
        // the worker) back to the thread that cleans up.
        struct Release {
            StreamWork* w;
            StreamWorker<Criterion>* worker;
            ~Release() {
                TETSTREAM_HANDOFF_RELEASE(worker);
                TETSTREAM_HANDOFF_RELEASE(w);
            }
        } release{w, &worker};
        refine_item(*w, worker, sink, input.path());
        return w;
    };
    auto write_stage = [&](StreamWork* w) {
        TETSTREAM_HANDOFF_ACQUIRE(&kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(w);
        TETSTREAM_HANDOFF_ACQUIRE(&result);
        result.flushed_pieces += w->flushed;
        result.input_tets += tets_in_blocks(w->input->tets.size(), w->item.first_block, w->item.end_block);
        result.input_blocks += w->item.end_block - w->item.first_block;
        if (w->item.last_of_chunk) {
            ++result.input_chunks;
            progress.advance(1, sink.bytes_written());
        }
        w->input.reset();
        TETSTREAM_HANDOFF_RELEASE(&result);
        work_pool.give(w);
    };

    try {
        run_serial_parallel_serial<StreamWork>(plan.threads, plan.tokens, read_stage, refine_stage, write_stage);
    } catch (...) {
        // A stage threw: the items and workers it let go of are destroyed
        // here, whichever stage they were in.
        work_pool.join();
        for (const auto& w : work_pool.items())
            w->input.reset();
        current.reset();
        join_chunks();
        for (const StreamWorker<Criterion>& w : workers)
            TETSTREAM_HANDOFF_ACQUIRE(&w);
        throw;
    }
    TETSTREAM_HANDOFF_ACQUIRE(&next);
    TETSTREAM_HANDOFF_ACQUIRE(&result);
    work_pool.join();
    join_chunks();
    progress.finish(sink.bytes_written());
    for (const StreamWorker<Criterion>& w : workers) {
        TETSTREAM_HANDOFF_ACQUIRE(&w);
        result.counters.merge(w.refiner.counters());
        if (w.breadth_first) result.counters.merge(w.breadth_first->counters());
        if (w.inner_refiner) {
            result.counters.merge(w.inner_refiner->counters());
            result.inner_points.face_points += w.inner_refiner->inner_counters().face_points;
            result.inner_points.inner_points += w.inner_refiner->inner_counters().inner_points;
            result.criterion_samples += w.inner_test->samples();
        }
        if (w.mark_test) {
            result.marked_edges.insert(result.marked_edges.end(), w.marked.begin(), w.marked.end());
            result.criterion_samples += w.mark_test->samples();
        }
        if constexpr (requires { w.criterion.samples(); }) result.criterion_samples += w.criterion.samples();
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

}  // namespace tetstream

// tetstream — the out-of-core refinement job; see refine_job.h.
#include "tetstream/stream/refine_job.h"

#include "tetstream/core/printable.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/info.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

#include "physical_memory.h"
#include "tetstream/stream/progress.h"
#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/stream/piece_builder.h"
#include "tsan_handoff.h"

namespace tetstream {
namespace {

/// One chunk in flight: its input and the piece being filled. Reused.
struct Work {
    Work(std::uint32_t attributes, std::uint64_t piece_bytes) : builder(attributes, piece_bytes) {}
    std::uint64_t chunk = 0;
    ChunkData input;
    PieceBuilder builder;
    std::uint64_t sequence = 0;
    std::uint64_t flushed = 0;
};

/// Per-thread engine state: refiner (with its edge cache), criterion (with
/// its grid accessors), and the chunk's corners sampled once.
template <class Criterion>
struct Worker {
    Worker(const RefineLimits& limits, const Criterion& prototype) : refiner(limits), criterion(prototype) {}
    TetRefiner refiner;
    Criterion criterion;
    std::vector<Vertex> corners;
};

[[noreturn, gnu::noinline]] void reject_leaf(const ChunkData& piece, const TetRecord& t) {
    const Vec3& a = piece.vertices[t.v[0]].position;
    const Vec3& b = piece.vertices[t.v[1]].position;
    const Vec3& c = piece.vertices[t.v[2]].position;
    const Vec3& d = piece.vertices[t.v[3]].position;
    const double relative = relative_volume(a, b, c, d);
    char text[320];
    std::snprintf(text, sizeof text,
                  "tetrahedron %u: a leaf is %s (relative volume %.3g, the floor is %.0e; its corners have levels "
                  "%u %u %u %u): the output is not written",
                  t.origin, relative < 0.0 ? "inverted" : "degenerate", relative, kDegenerateRelativeVolume,
                  piece.vertices[t.v[0]].level, piece.vertices[t.v[1]].level, piece.vertices[t.v[2]].level,
                  piece.vertices[t.v[3]].level);
    throw RefineError(text);
}

/// Every leaf of a piece is checked before the piece is written: an
/// inverted or degenerate leaf stops the job (the shape rule,
/// docs/algorithm.md, is there so that none is ever made; this is the
/// guarantee that none passes unseen). One pass over the piece's records,
/// off the engine's loop.
void check_leaves(const ChunkData& piece) {
    for (const TetRecord& t : piece.tets)
        if (!is_sound_tetrahedron(piece.vertices[t.v[0]].position, piece.vertices[t.v[1]].position,
                                  piece.vertices[t.v[2]].position, piece.vertices[t.v[3]].position)) [[unlikely]]
            reject_leaf(piece, t);
}

/// The leaf sink: into the piece, flushing it (checked) to the writer when full.
struct FlushingSink {
    Work& work;
    TetsWriter& writer;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        work.builder(a, b, c, d);
        if (work.builder.full()) {
            check_leaves(work.builder.piece());
            writer.append_chunk(work.builder.piece());
            work.builder.reset(work.chunk, ++work.sequence);
            ++work.flushed;
        }
    }
};

/// ThreadSanitizer hand-off token for the pipeline's stage objects
/// (tsan_handoff.h); its address is all that is used.
constexpr char kStagesBuilt = 0;

/// The pipeline for one criterion type; `prototype` is copied per thread.
template <class Criterion>
RefineJobResult run_pipeline(const RefineJobOptions& o, TetsReader& reader, const TetsHeader& header,
                             const Criterion& prototype, std::chrono::steady_clock::time_point start) {
    const std::uint64_t end_chunk = std::min(o.end_chunk, reader.chunk_count());
    // TBB runs no more workers than the machine has: more would be reported
    // and sized for (a piece buffer per token) without running.
    const unsigned available = static_cast<unsigned>(tbb::info::default_concurrency());
    const unsigned threads = o.threads ? std::min(o.threads, available) : available;
    const unsigned tokens = std::max(1u, threads * std::max(1u, o.tokens_per_thread));
    // Each chunk in flight holds a piece of up to piece_bytes, its hash
    // slots, and its encoded copy while it is written: about 2.5 times.
    const double buffers = 2.5 * double(tokens) * double(o.piece_bytes);
    const double memory = physical_memory_bytes();
    if (buffers > 0.5 * memory) {
        char text[256];
        std::snprintf(text, sizeof text,
                      "%u chunks in flight with pieces of %.0f MiB need about %.1f GB of buffers, more than half this "
                      "machine's %.1f GB: use smaller pieces or fewer tokens",
                      tokens, double(o.piece_bytes) / double(1 << 20), buffers * 1e-9, memory * 1e-9);
        throw SettingError(text);
    }
    if (o.piece_bytes < (1u << 16)) throw SettingError("piece size must be at least 64 KiB");

    TetsWriter writer(o.output, header);

    RefineJobResult result;
    result.threads = threads;
    result.threads_requested = o.threads;
    result.tokens = tokens;
    // One Work per token, owned here; the pipeline passes them around by
    // pointer and returns each to the free list in its last stage.
    std::vector<std::unique_ptr<Work>> storage;
    std::vector<Work*> free_work;
    std::mutex pool_mutex;
    for (unsigned i = 0; i < tokens; ++i) {
        storage.push_back(std::make_unique<Work>(header.attribute_count, o.piece_bytes));
        free_work.push_back(storage.back().get());
    }
    tbb::enumerable_thread_specific<Worker<Criterion>> workers([&] { return Worker<Criterion>(o.limits, prototype); });
    ProgressThrottle progress(o.progress, "refine", end_chunk - o.first_chunk);

    std::uint64_t next = o.first_chunk;
    // Hand-off tokens for ThreadSanitizer (tsan_handoff.h): &next for the
    // input stage's state, &result for the output stage's, each Work for the
    // item it carries.
    TETSTREAM_HANDOFF_RELEASE(&next);
    TETSTREAM_HANDOFF_RELEASE(&result);
    for (Work* w : free_work)
        TETSTREAM_HANDOFF_RELEASE(w);
    // Reader: serial, in chunk order.
    auto read_stage = [&](tbb::flow_control& fc) -> Work* {
        TETSTREAM_HANDOFF_ACQUIRE(&kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(&next);
        if (next == end_chunk) {
            fc.stop();
            TETSTREAM_HANDOFF_RELEASE(&next);
            return nullptr;
        }
        Work* w;
        {
            std::lock_guard lock(pool_mutex);
            w = free_work.back();
            free_work.pop_back();
        }
        TETSTREAM_HANDOFF_ACQUIRE(w);
        w->chunk = next++;
        reader.read_chunk(w->chunk, w->input);
        TETSTREAM_HANDOFF_RELEASE(&next);
        TETSTREAM_HANDOFF_RELEASE(w);
        return w;
    };
    // Engine: parallel, one worker (refiner, criterion) per thread.
    auto refine_stage = [&](Work* w) -> Work* {
        TETSTREAM_HANDOFF_ACQUIRE(&kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(w);
        Worker<Criterion>& worker = workers.local();
        // On an error the item never reaches the last stage: hand
        // it (and the worker) back to the thread that cleans up.
        struct Release {
            Work* w;
            Worker<Criterion>* worker;
            ~Release() {
                TETSTREAM_HANDOFF_RELEASE(worker);
                TETSTREAM_HANDOFF_RELEASE(w);
            }
        } release{w, &worker};
        w->sequence = 0;
        w->flushed = 0;
        w->builder.reset(w->chunk, 0);
        worker.corners.assign(w->input.vertices.begin(), w->input.vertices.end());
        for (Vertex& v : worker.corners)
            worker.criterion.sample(v);
        FlushingSink sink{*w, writer};
        for (std::size_t t = 0; t < w->input.tets.size(); ++t) {
            const TetRecord& r = w->input.tets[t];
            w->builder.set_origin(static_cast<std::uint32_t>(t));
            try {
                worker.refiner.refine(worker.corners.data(), r.v, worker.criterion, sink, corners_sampled);
            } catch (const RefineError& e) {
                throw RefineError(o.input + ": chunk " + std::to_string(w->chunk) + ", tetrahedron " +
                                  std::to_string(t) + ": " + e.what());
            }
        }
        try {
            check_leaves(w->builder.piece());  // the chunk's last piece, written by the next stage
        } catch (const RefineError& e) {
            throw RefineError(o.input + ": chunk " + std::to_string(w->chunk) + ", " + e.what());
        }
        return w;
    };
    // Writer: serial, in chunk order.
    auto write_stage = [&](Work* w) {
        TETSTREAM_HANDOFF_ACQUIRE(&kStagesBuilt);
        TETSTREAM_HANDOFF_ACQUIRE(w);
        TETSTREAM_HANDOFF_ACQUIRE(&result);
        if (!w->builder.empty()) writer.append_chunk(w->builder.piece());
        result.flushed_pieces += w->flushed;
        result.input_tets += w->input.tets.size();
        ++result.input_chunks;
        progress.advance(1, writer.bytes_written());
        TETSTREAM_HANDOFF_RELEASE(&result);
        TETSTREAM_HANDOFF_RELEASE(w);
        std::lock_guard lock(pool_mutex);
        free_work.push_back(w);
    };

    tbb::task_arena arena(static_cast<int>(threads));
    try {
        arena.execute([&] {
            const tbb::filter<void, void> stages =
                tbb::make_filter<void, Work*>(tbb::filter_mode::serial_in_order, read_stage) &
                tbb::make_filter<Work*, Work*>(tbb::filter_mode::parallel, refine_stage) &
                tbb::make_filter<Work*, void>(tbb::filter_mode::serial_in_order, write_stage);
            // The stage objects (TBB's copies of them) are written here and
            // read by the workers.
            TETSTREAM_HANDOFF_RELEASE(&kStagesBuilt);
            tbb::parallel_pipeline(tokens, stages);
        });
    } catch (...) {
        // A stage threw: the items and workers it let go of are destroyed
        // here, whichever stage they were in.
        for (const auto& w : storage)
            TETSTREAM_HANDOFF_ACQUIRE(w.get());
        for (const Worker<Criterion>& w : workers)
            TETSTREAM_HANDOFF_ACQUIRE(&w);
        throw;
    }
    TETSTREAM_HANDOFF_ACQUIRE(&next);
    TETSTREAM_HANDOFF_ACQUIRE(&result);
    {
        std::lock_guard lock(pool_mutex);
        for (Work* w : free_work)
            TETSTREAM_HANDOFF_ACQUIRE(w);
    }
    progress.finish(writer.bytes_written());
    for (const Worker<Criterion>& w : workers) {
        TETSTREAM_HANDOFF_ACQUIRE(&w);
        result.counters.merge(w.refiner.counters());
        if constexpr (requires { w.criterion.samples(); }) result.grid_samples += w.criterion.samples();
    }
    result.output = writer.finish(reader.chunk_count());
    result.output_bytes = std::filesystem::file_size(o.output);
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
}

/// The sampled grids' names become the leaves' attribute names, and the
/// names of export's point-data arrays: each must fit the header, be one
/// the leaves do not already use, and not be "level" (export's own array).
void check_attribute_names(const std::vector<std::string>& names) {
    for (std::size_t a = 0; a < names.size(); ++a) {
        const std::string& n = names[a];
        if (n.size() > static_cast<std::size_t>(kMaxAttributeNameBytes))
            throw GridError("grid name '" + printable(n) + "' makes an attribute name of " + std::to_string(n.size()) +
                            " bytes; a .tets attribute name holds " + std::to_string(kMaxAttributeNameBytes) +
                            ": rename the grid");
        if (n == "level")
            throw GridError("a grid named 'level' would hide the leaves' level array in an export: rename the grid");
        for (std::size_t b = 0; b < a; ++b)
            if (names[b] == n)
                throw GridError("two sampled grids are named '" + printable(n) +
                                "': their values would share one name; rename one of them");
    }
}

}  // namespace

ChunkRange parse_chunk_range(const std::string& text) {
    const std::string expected = "expected A:B, a half-open range of chunk numbers (decimal, B above A), got '";
    const auto colon = text.find(':');
    auto number = [&](const std::string& part) {
        if (part.empty() || part.size() > 19 || part.find_first_not_of("0123456789") != std::string::npos)
            throw SettingError(expected + text + "'");
        return std::stoull(part);
    };
    if (colon == std::string::npos) throw SettingError(expected + text + "'");
    const ChunkRange r{number(text.substr(0, colon)), number(text.substr(colon + 1))};
    if (r.end <= r.first) throw SettingError(expected + text + "': B must be above A");
    return r;
}

RefineJobResult run_refine_job(const RefineJobOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    TetsReader reader(o.input);
    const std::uint64_t end_chunk = std::min(o.end_chunk, reader.chunk_count());
    if (o.first_chunk > end_chunk)
        throw SettingError(o.input + ": chunk range starts at " + std::to_string(o.first_chunk) +
                                    " but the file has " + std::to_string(reader.chunk_count()) + " chunks");
    TetsHeader header;
    header.kind = TetsKind::leaves;
    header.generator = o.generator;
    if (o.split_rules.empty()) {
        if (!o.grid_files.empty()) throw GridError("grids given without a split rule: say which criterion reads them");
        header.attribute_count = 1;
        header.attribute_names[0] = "phi";
        const AnalyticSphereCriterion sphere(o.sphere.center, o.sphere.radius);
        return run_pipeline(o, reader, header, sphere, start);
    }
    // Grid criteria: everything checked before any work starts.
    GridSet grids = o.grids ? *o.grids : GridSet{};
    for (const std::string& file : o.grid_files)
        grids.load(file);
    std::vector<SplitRule> rules;
    for (const std::string& text : o.split_rules)
        rules.push_back(parse_split_rule(text));
    FieldPlan plan = plan_fields(rules, grids);
    check_attribute_names(plan.attribute_names);
    header.attribute_count = static_cast<std::uint32_t>(plan.attribute_names.size());
    for (std::size_t a = 0; a < plan.attribute_names.size(); ++a)
        header.attribute_names[a] = plan.attribute_names[a];
    const FieldCriterion prototype(grids, plan);
    const auto prepared = std::chrono::steady_clock::now();
    RefineJobResult result = run_pipeline(o, reader, header, prototype, prepared);
    result.prepare_seconds = std::chrono::duration<double>(prepared - start).count();
    return result;
}

}  // namespace tetstream

// tetstream — a refinement job into a dataset; see dataset_job.h.
#include "tetstream/stream/dataset_job.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <xxhash.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>

#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/chunk_pipeline.h"
#include "tetstream/stream/detail/tsan_handoff.h"

#include "decimal.h"
#include "refine_stream_instances.h"

namespace tetstream {
namespace {

namespace fs = std::filesystem;

double seconds_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::uint64_t parse_count(const std::string& text, const std::string& what, const std::string& whole) {
    const std::optional<std::uint64_t> n = detail::parse_decimal(text);
    if (!n) throw SettingError("expected " + what + ", got '" + whole + "'");
    return *n;
}

/// A double in the job key: 17 significant digits, so it reads back to the same bits.
std::string exact_decimal(double v) {
    char s[40];
    std::snprintf(s, sizeof s, "%.17g", v);
    return s;
}

std::uint64_t file_digest(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot read it to identify the job");
    XXH3_state_t* state = XXH3_createState();
    XXH3_64bits_reset(state);
    std::vector<char> buffer(1 << 20);
    while (in) {
        in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
        XXH3_64bits_update(state, buffer.data(), static_cast<std::size_t>(in.gcount()));
    }
    const std::uint64_t digest = XXH3_64bits_digest(state);
    XXH3_freeState(state);
    return digest;
}

/// The probe's sink: the estimated cost of the leaves it sees, keeping
/// none. A leaf that stopped above the probe's level cap is final: 1. A
/// leaf at the cap may split on; it counts for the leaves it would make if
/// the refinement below went on as near a surface (four times as many a
/// level: the criteria of docs/criteria.md mostly act on surfaces) until
/// its longest edge reached the minimum length, or the level limit.
struct LeafCost {
    std::uint32_t cap = 0;
    std::uint32_t levels_left = 0;  ///< below the cap: max_level - cap, at most kMaxCostLevels
    double min_length2 = 0.0;
    std::uint64_t cost = 0;
    static constexpr std::uint32_t kMaxCostLevels = 10;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        if (std::max({a.level, b.level, c.level, d.level}) < cap) {
            ++cost;
            return;
        }
        double longest2 = 0.0;
        const Vertex* v[4] = {&a, &b, &c, &d};
        for (int i = 0; i < 4; ++i)
            for (int j = i + 1; j < 4; ++j)
                longest2 = std::max(longest2, squared_length(*v[i], *v[j]));
        std::uint32_t levels = 0;
        while (levels < levels_left && longest2 > min_length2) {
            longest2 *= 0.25;
            ++levels;
        }
        cost += std::uint64_t(1) << (2 * levels);
    }
};

/// A thread's probe: refiners by level cap (a chunk's deepest corner plus
/// kProbeLevels), and its criterion.
template <class Criterion>
struct Probe {
    Probe(const RefineLimits& job_limits, const Criterion& prototype) : limits(job_limits), criterion(prototype) {}
    TetRefiner& refiner(std::uint32_t cap) {
        for (auto& [c, r] : refiners)
            if (c == cap) return *r;
        RefineLimits l = limits;
        l.max_level = cap;
        refiners.emplace_back(cap, std::make_unique<TetRefiner>(l));
        return *refiners.back().second;
    }
    RefineLimits limits;
    Criterion criterion;
    std::vector<std::pair<std::uint32_t, std::unique_ptr<TetRefiner>>> refiners;
};

/// The probe's cost of blocks [first, end) of a chunk, into costs[first, end).
template <class Criterion>
void probe_blocks(Probe<Criterion>& probe, const ChunkData& chunk, std::uint32_t cap, std::uint64_t first,
                  std::uint64_t end, std::uint64_t* costs) {
    const RefineLimits& limits = probe.limits;
    TetRefiner& refiner = probe.refiner(cap);
    for (std::uint64_t b = first; b < end; ++b) {
        LeafCost count{cap, std::min(limits.max_level - cap, LeafCost::kMaxCostLevels),
                       limits.min_length * limits.min_length};
        const std::size_t stop = std::min<std::size_t>(chunk.tets.size(), (b + 1) * kWorkBlockTets);
        for (std::size_t t = b * kWorkBlockTets; t < stop; ++t) {
            const auto& v = chunk.tets[t].v;
            const std::array<Vertex, 4> corners{chunk.vertices[v[0]], chunk.vertices[v[1]], chunk.vertices[v[2]],
                                                chunk.vertices[v[3]]};
            refiner.refine(corners, probe.criterion, count);
        }
        costs[b] = count.cost;
    }
}

template <class Criterion>
std::vector<std::uint64_t> estimate_with(const Criterion& prototype, const PreparedRefineJob& job, TetsReader& input) {
    const RefineLimits& limits = job.options().limits;
    const WorkBlocks blocks(input.index());
    std::vector<std::uint64_t> costs(blocks.count(), 0);
    tbb::enumerable_thread_specific<Probe<Criterion>> probes([&] { return Probe<Criterion>(limits, prototype); });
    const unsigned threads = pipeline_threads(job.options().threads);
    tbb::task_arena arena(static_cast<int>(threads));
    ChunkData chunk;
    for (std::uint64_t c = 0; c < input.chunk_count(); ++c) {
        input.read_chunk(c, chunk);
        std::uint32_t deepest = 0;
        for (const Vertex& v : chunk.vertices)
            deepest = std::max<std::uint32_t>(deepest, v.level);
        const std::uint32_t cap = std::min(limits.max_level, deepest + kProbeLevels);
        const std::uint64_t first = blocks.first_of_chunk(c);
        // Hand-offs through TBB, which ThreadSanitizer cannot see
        // (tsan_handoff.h): the chunk to the tasks, the costs back.
        TETSTREAM_HANDOFF_RELEASE(&chunk);
        arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<std::uint64_t>(0, blocks.blocks_in_chunk(c)), [&](const auto& range) {
                TETSTREAM_HANDOFF_ACQUIRE(&chunk);
                Probe<Criterion>& probe = probes.local();
                TETSTREAM_HANDOFF_ACQUIRE(&probe);
                probe_blocks(probe, chunk, cap, range.begin(), range.end(), costs.data() + first);
                TETSTREAM_HANDOFF_RELEASE(&probe);
                TETSTREAM_HANDOFF_RELEASE(&costs);
            });
        });
        TETSTREAM_HANDOFF_ACQUIRE(&costs);
    }
    for (Probe<Criterion>& probe : probes)
        TETSTREAM_HANDOFF_ACQUIRE(&probe);  // destroyed on this thread
    return costs;
}

/// The sink of refine_units: each piece into its unit's part, created at
/// the unit's first piece and finished at its last block. Units are added
/// (add) by the pipeline's input stage before any of their items is issued.
class DatasetSink {
public:
    DatasetSink(const DatasetManifest& m, const std::string& dir, const TetsHeader& header)
        : manifest_(m), dir_(dir), header_(header), units_(m.units.size()) {}

    void add(std::uint64_t u) {
        if (units_[u]) throw SettingError(dir_ + ": unit " + std::to_string(u) + " handed out twice");
        auto unit = std::make_unique<Unit>();
        unit->remaining = manifest_.units[u].end_block - manifest_.units[u].first_block;
        unit->path = part_path(dir_, u);
        unit->header = header_;
        unit->header.generator = part_generator(manifest_, u, header_.generator);
        units_[u] = std::move(unit);
        ++added_;
    }

    void append_chunk(const ChunkData& piece) {
        Unit& u = unit_of(manifest_.chunk_first_block[piece.source_chunk] + (piece.sequence >> 32));
        std::call_once(u.created, [&] { u.writer = std::make_unique<TetsWriter>(u.path, u.header); });
        bytes_ += u.writer->append_chunk(piece).bytes;
    }

    void block_done(std::uint64_t block) {
        Unit& u = unit_of(block);
        if (--u.remaining != 0) return;
        u.writer->finish(manifest_.input_chunks);
        u.writer.reset();
        ++finished_;
    }

    std::uint64_t bytes_written() const { return bytes_; }
    std::uint64_t added() const { return added_; }
    std::uint64_t finished() const { return finished_; }

private:
    struct Unit {
        std::atomic<std::uint64_t> remaining{0};
        std::string path;
        TetsHeader header;
        std::once_flag created;
        std::unique_ptr<TetsWriter> writer;
    };
    Unit& unit_of(std::uint64_t block) {
        const auto after = std::upper_bound(manifest_.units.begin(), manifest_.units.end(), block,
                                            [](std::uint64_t b, const DatasetUnit& u) { return b < u.first_block; });
        return *units_[static_cast<std::size_t>(after - manifest_.units.begin()) - 1];
    }
    const DatasetManifest& manifest_;
    std::string dir_;
    TetsHeader header_;
    std::vector<std::unique_ptr<Unit>> units_;  // by unit number; null: not handed to this run
    std::uint64_t added_ = 0;                   // by the input stage only
    std::atomic<std::uint64_t> bytes_{0}, finished_{0};
};

template <class Criterion>
RefineJobResult refine_units_with(const Criterion& criterion, const PreparedRefineJob& job, const DatasetManifest& m,
                                  const std::string& dir, const std::function<bool(std::uint64_t&)>& next_unit) {
    const RefineJobOptions& o = job.options();
    const auto start = std::chrono::steady_clock::now();
    TetsReader reader(o.input);
    if (reader.summary().digest != m.input_digest || reader.chunk_count() != m.input_chunks)
        throw SettingError(dir + ": the dataset was made from another input than " + o.input);
    DatasetSink sink(m, dir, job.header_for(reader));
    StreamSettings settings = stream_settings(job, reader);
    settings.next_blocks = [&](BlockRange& range) {
        std::uint64_t u = 0;
        if (!next_unit(u)) return false;
        if (u >= m.units.size())
            throw SettingError(dir + ": unit " + std::to_string(u) + " is not one of the plan's " +
                               std::to_string(m.units.size()));
        sink.add(u);
        range = {m.units[u].first_block, m.units[u].end_block};
        return true;
    };
    const StreamResult s = refine_stream(reader, criterion, sink, settings);
    if (sink.finished() != sink.added())
        throw std::logic_error(dir + ": " + std::to_string(sink.added() - sink.finished()) + " units were not finished");
    RefineJobResult r = job_result(job, s);
    r.output_bytes = sink.bytes_written();
    r.output.tet_count = s.counters.leaves;
    r.output.chunk_count = sink.finished();
    r.seconds = seconds_since(start);
    return r;
}

bool dataset_file(const std::string& name) {
    auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
    auto ends = [&](const char* e) {
        const std::size_t n = std::char_traits<char>::length(e);
        return name.size() >= n && name.compare(name.size() - n, n, e) == 0;
    };
    return name == kManifestName || (starts("unit-") && ends(".tets")) || (starts("shard-") && ends(".json"));
}

/// The dataset file a temporary (atomic_file.h) is being written for, or
/// empty if `name` is not a temporary of a dataset file.
std::string temporary_target(const std::string& name) {
    std::string target = temporary_target_name(name);
    return dataset_file(target) ? target : std::string();
}

void write_shard_record(const std::string& dir, const DatasetJobOptions& o, const DatasetJobResult& r,
                        const DatasetManifest& m, const std::string& generator) {
    char host[256] = "";
    if (const char* h = std::getenv("HOSTNAME")) std::snprintf(host, sizeof host, "%s", h);
    const nlohmann::json j = {{"dataset", hex_digest(m.id)},
                              {"shard", {o.shard.index, o.shard.count}},
                              {"units", {r.shard_units.first, r.shard_units.end}},
                              {"units_refined", r.units_refined},
                              {"units_kept", r.units_kept},
                              {"leaves", r.shard_leaves},
                              {"digest", hex_digest(r.shard_digest)},
                              {"estimated_cost", r.shard_cost},
                              {"seconds", r.refined.seconds},
                              {"threads", r.refined.threads},
                              {"host", host},
                              {"generator", generator}};
    const std::string text = j.dump(1) + "\n";
    AtomicOutputFile out(shard_record_path(dir, o.shard.index, o.shard.count));
    out.write(text.data(), text.size());
    out.commit();
}

}  // namespace

ShardSpec parse_shard(const std::string& text) {
    const std::string expected = "I/N, shard I of N (decimal, 0 <= I < N)";
    const auto slash = text.find('/');
    if (slash == std::string::npos) throw SettingError("expected " + expected + ", got '" + text + "'");
    const ShardSpec s{parse_count(text.substr(0, slash), expected, text), parse_count(text.substr(slash + 1), expected, text)};
    if (s.count == 0 || s.index >= s.count)
        throw SettingError("expected " + expected + ", got '" + text + "': I must be below N");
    return s;
}

ShardSpec shard_from_slurm_environment() {
    auto get = [](const char* name) -> std::string {
        const char* v = std::getenv(name);
        return v ? v : "";
    };
    const std::string id = get("SLURM_ARRAY_TASK_ID"), min = get("SLURM_ARRAY_TASK_MIN"),
                      count = get("SLURM_ARRAY_TASK_COUNT"), step = get("SLURM_ARRAY_TASK_STEP");
    if (id.empty() || min.empty() || count.empty())
        throw SettingError("not a task of a Slurm array job: SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_MIN and "
                           "SLURM_ARRAY_TASK_COUNT are not all set (submit with sbatch --array=0-N-1, or give I/N)");
    const std::string what = "a number in the Slurm array variables";
    const std::uint64_t i = parse_count(id, what, id), lo = parse_count(min, what, min),
                        n = parse_count(count, what, count), s = step.empty() ? 1 : parse_count(step, what, step);
    if (n == 0 || s == 0 || i < lo || (i - lo) % s != 0 || (i - lo) / s >= n)
        throw SettingError("Slurm array task " + id + " is not one of " + count + " tasks " + min + ", " + min + " + " +
                           (step.empty() ? "1" : step) + ", ...: use an array of consecutive task numbers (--array=0-" +
                           std::to_string(n ? n - 1 : 0) + ")");
    return {(i - lo) / s, n};
}

std::string refine_job_key(const PreparedRefineJob& job) {
    const RefineJobOptions& o = job.options();
    const RefineLimits& l = o.limits;
    std::string key = "limits max_level=" + std::to_string(l.max_level) + " min_length=" + exact_decimal(l.min_length) +
                      " max_length=" + exact_decimal(l.max_length) +
                      " diagonal=" + std::to_string(static_cast<int>(l.octahedron_diagonal)) +
                      " shape_slack=" + std::to_string(l.shape_slack) + "; piece_bytes=" + std::to_string(o.piece_bytes);
    if (o.split_rules.empty()) {
        key += "; sphere center=" + exact_decimal(o.sphere.center[0]) + "," + exact_decimal(o.sphere.center[1]) + "," +
               exact_decimal(o.sphere.center[2]) + " radius=" + exact_decimal(o.sphere.radius);
        return key;
    }
    key += "; rules";
    for (const std::string& r : o.split_rules)
        key += " " + r;
    key += "; grids";
    for (const std::string& g : o.grid_files) {
        const auto colon = g.find(".vdb:");
        key += ' ';
        key += hex_digest(file_digest(GridSet::file_of(g)));
        if (colon != std::string::npos) key.append(g, colon + 4);
    }
    if (o.grids) key += "; grids in memory (not identified)";
    return key;
}

std::vector<std::uint64_t> estimate_block_costs(const PreparedRefineJob& job, TetsReader& input) {
    if (const FieldCriterion* field = job.field_criterion()) return estimate_with(*field, job, input);
    return estimate_with(*job.sphere_criterion(), job, input);
}

DatasetManifest plan_dataset(const PreparedRefineJob& job, const std::string& dir, std::uint64_t units, bool* planned) {
    if (planned) *planned = false;
    TetsReader input(job.options().input);
    const std::string key = refine_job_key(job);
    std::error_code ec;
    if (fs::exists(manifest_path(dir), ec)) {
        DatasetManifest m = read_manifest(dir);
        std::string differs;
        if (m.input_digest != input.summary().digest || m.input_tets != input.summary().tet_count ||
            m.input_chunks != input.chunk_count())
            differs = "it was made from another input (" + m.input + ")";
        else if (m.job_key != key)
            differs = "its options differ: it was made with\n  " + m.job_key + "\nthis job is\n  " + key;
        if (!differs.empty())
            throw SettingError(dir + " holds a dataset of another job: " + differs +
                               "\nrestart to discard it, or write into another directory");
        return m;
    }
    std::vector<std::uint64_t> costs = estimate_block_costs(job, input);
    const DatasetManifest made = make_manifest(input, key, plan_units(costs, units));
    write_manifest(dir, made);
    if (planned) *planned = true;
    // Another shard may have planned at the same time: the one on disk is
    // the plan (the same, unless the programs differ).
    return read_manifest(dir);
}

bool holds_other_files(const std::string& dir) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec) || fs::exists(manifest_path(dir), ec)) return false;
    // A dataset's own files and temporaries are not "other": a shard that
    // started a moment earlier may be writing the manifest.
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string name = entry.path().filename().string();
        if (!dataset_file(name) && temporary_target(name).empty()) return true;
    }
    return false;
}

std::uint64_t remove_dataset_files(const std::string& dir) {
    std::error_code ec;
    std::vector<std::string> files, temporary_targets;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string name = entry.path().filename().string();
        if (dataset_file(name))
            files.push_back(entry.path().string());
        else if (const std::string target = temporary_target(name); !target.empty())
            temporary_targets.push_back((fs::path(dir) / target).string());
    }
    std::uint64_t removed = 0;
    for (const std::string& f : files)
        removed += fs::remove(f, ec) ? 1 : 0;
    std::sort(temporary_targets.begin(), temporary_targets.end());
    temporary_targets.erase(std::unique(temporary_targets.begin(), temporary_targets.end()), temporary_targets.end());
    for (const std::string& t : temporary_targets)
        removed += remove_abandoned_temporaries(t);
    return removed;
}

std::string check_part(const DatasetManifest& m, const std::string& dir, std::uint64_t unit) {
    const std::string path = part_path(dir, unit);
    std::error_code ec;
    if (!fs::exists(path, ec)) return path + ": missing";
    try {
        TetsReader part(path);
        if (std::string fault = part_fault(m, unit, part); !fault.empty()) return path + ": " + fault;
        ChunkData chunk;
        for (std::uint64_t k = 0; k < part.chunk_count(); ++k)
            part.read_chunk(k, chunk);
    } catch (const Error& e) {
        return e.what();
    }
    return {};
}

RefineJobResult refine_units(const PreparedRefineJob& job, const DatasetManifest& m, const std::string& dir,
                             const std::function<bool(std::uint64_t&)>& next_unit) {
    if (const FieldCriterion* field = job.field_criterion()) return refine_units_with(*field, job, m, dir, next_unit);
    return refine_units_with(*job.sphere_criterion(), job, m, dir, next_unit);
}

RefineJobResult refine_units(const PreparedRefineJob& job, const DatasetManifest& m, const std::string& dir,
                             std::vector<std::uint64_t> units) {
    if (units.empty()) return {};
    std::sort(units.begin(), units.end());
    std::size_t next = 0;
    return refine_units(job, m, dir, [&](std::uint64_t& u) {
        if (next == units.size()) return false;
        u = units[next++];
        return true;
    });
}

PartOnDisk take_stock_of_part(const DatasetManifest& m, const std::string& dir, std::uint64_t unit) {
    PartOnDisk part;
    part.fault = check_part(m, dir, unit);
    part.sound = part.fault.empty();
    if (part.sound) return part;
    const std::string path = part_path(dir, unit);
    std::error_code ec;
    part.replaced = fs::exists(path, ec);
    part.temporaries_removed = remove_abandoned_temporaries(path);
    return part;
}

std::uint64_t prepare_dataset_directory(const PreparedRefineJob& job, const std::string& dir, bool restart) {
    std::error_code ec;
    if (holds_other_files(dir))
        throw IoError(dir + ": exists, holds other files and no " + kManifestName +
                      ": not a dataset; give a new or an empty directory");
    if (fs::equivalent(job.options().input, dir, ec))
        throw IoError(dir + ": the output dataset is the input: refusing to overwrite it");
    std::error_code made;
    fs::create_directories(dir, made);
    if (!fs::is_directory(dir, ec))
        throw IoError(dir + ": cannot create the dataset's directory" + (made ? ": " + made.message() : std::string()));
    return restart ? remove_dataset_files(dir) : 0;
}

namespace {

/// The shard's units without a sound part; the kept and the replaced
/// counted in `r`, the killed writers' temporaries removed.
std::vector<std::uint64_t> units_to_refine(const DatasetManifest& m, const std::string& dir, DatasetJobResult& r) {
    std::vector<std::uint64_t> pending;
    for (std::uint64_t u = r.shard_units.first; u < r.shard_units.end; ++u) {
        r.shard_cost += m.units[u].cost;
        const PartOnDisk part = take_stock_of_part(m, dir, u);
        if (part.sound) {
            ++r.units_kept;
            continue;
        }
        if (part.replaced) r.replaced.push_back(part.fault);
        r.temporaries_removed += part.temporaries_removed;
        pending.push_back(u);
    }
    return pending;
}

std::uint64_t units_missing(const DatasetManifest& m, const std::string& dir) {
    std::uint64_t missing = 0;
    std::error_code ec;
    for (std::uint64_t u = 0; u < m.units.size(); ++u)
        missing += fs::exists(part_path(dir, u), ec) ? 0 : 1;
    return missing;
}

}  // namespace

DatasetJobResult run_dataset_job(const PreparedRefineJob& job, const DatasetJobOptions& o) {
    DatasetJobResult r;
    const std::string& dir = o.directory;
    r.temporaries_removed += prepare_dataset_directory(job, dir, o.restart);
    const auto plan_start = std::chrono::steady_clock::now();
    const DatasetManifest m = plan_dataset(job, dir, o.units, &r.planned);
    r.plan_seconds = seconds_since(plan_start);
    r.units_total = m.units.size();
    r.shard_units = shard_units(m.units, o.shard.index, o.shard.count);
    for (const DatasetUnit& u : m.units)
        r.plan_cost += u.cost;
    if (o.plan_only) {
        r.units_missing = units_missing(m, dir);
        return r;
    }
    const auto check_start = std::chrono::steady_clock::now();
    const std::vector<std::uint64_t> pending = units_to_refine(m, dir, r);
    r.check_seconds = seconds_since(check_start);
    r.refined = refine_units(job, m, dir, pending);
    r.units_refined = pending.size();
    for (std::uint64_t u = r.shard_units.first; u < r.shard_units.end; ++u) {
        const TetsReader part(part_path(dir, u));
        r.shard_leaves += part.summary().tet_count;
        r.shard_digest += part.summary().digest;
    }
    write_shard_record(dir, o, r, m, job.options().generator);
    r.units_missing = units_missing(m, dir);
    return r;
}

}  // namespace tetstream

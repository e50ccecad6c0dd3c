// tetstream-mpi — the MPI driver: `mpirun -np K tetstream-mpi refine IN -o DIR
// [options]` refines a job into a dataset (stream/dataset_job.h) on K ranks;
// `mpirun -np K tetstream-mpi verify DIR [--input IN]` checks it, each rank
// a share of its chunks, merged on rank 0 (run_verify, verify_shares.h);
// `mpirun -np K tetstream-mpi export DIR -o OUT.pvtu` writes its pieces, each
// rank a share (run_export).
//
//   1. rank 0 plans the dataset (or reads and checks the plan already in
//      DIR); every rank then reads the manifest from the shared file system;
//   2. the ranks check the parts already in DIR, each a share of them
//      (checksums read), and agree on the units still to do;
//   3. rank 0 hands those out one at a time (unit_handout.h); every rank
//      refines with all its cores through the pipeline, each unit into its
//      part;
//   4. rank 0 reports: the dataset is complete when the command returns.
// The leaves and digest are a single run's for any K and any thread count.
// A rank that fails aborts the job (MPI_Abort): finished parts stay, and the
// same command resumes. The options are tetstream refine's (refine_options.h).
#include <mpi.h>
#include <unistd.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <cstdio>
#include <exception>
#include <thread>

#include "cli.h"
#include "report_json.h"
#include "refine_options.h"
#include "export_options.h"
#include "verify_options.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/dataset_job.h"
#include "tetstream/stream/verify_shares.h"
#include "tetstream/stream/work_blocks.h"
#include "unit_handout.h"

namespace {

using namespace tetstream;

struct RankStats {
    double units = 0, leaves = 0, seconds = 0, bytes = 0;
};

constexpr int kShareTag = 7;
constexpr std::uint64_t kMessageBytes = std::uint64_t(1) << 30;

[[noreturn]] void abort_job(int rank, const std::string& what) {
    std::fprintf(stderr, "tetstream-mpi: rank %d: error: %s\n", rank, what.c_str());
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 1);
    std::_Exit(1);
}

/// Steps 1 and 2: the manifest, and the units no rank found sound.
DatasetManifest plan_and_check(const PreparedRefineJob& job, const cli::RefineCommand& o, int rank, int ranks,
                               std::vector<std::uint64_t>& pending, std::uint64_t& replaced) {
    const std::string& dir = o.job.output;
    if (rank == 0) {
        prepare_dataset_directory(job, dir, o.restart);
        plan_dataset(job, dir, o.units);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    const DatasetManifest m = plan_dataset(job, dir, o.units);  // read and checked by every rank
    std::vector<unsigned char> todo(m.units.size(), 0);
    std::uint64_t faulty = 0;
    for (std::uint64_t u = static_cast<std::uint64_t>(rank); u < m.units.size(); u += static_cast<std::uint64_t>(ranks)) {
        const PartOnDisk part = take_stock_of_part(m, dir, u);
        todo[u] = part.sound ? 0 : 1;
        faulty += part.replaced;
    }
    MPI_Allreduce(MPI_IN_PLACE, todo.data(), static_cast<int>(todo.size()), MPI_UNSIGNED_CHAR, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(&faulty, &replaced, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    for (std::uint64_t u = 0; u < m.units.size(); ++u)
        if (todo[u]) pending.push_back(u);
    return m;
}

/// Step 3 on rank 0: serve on this thread, refine on another.
RefineJobResult refine_on_rank0(const PreparedRefineJob& job, const DatasetManifest& m, const std::string& dir,
                                const std::vector<std::uint64_t>& pending, int ranks) {
    mpi::UnitQueue queue(pending);
    RefineJobResult local;
    std::exception_ptr failure;
    std::thread worker([&] {
        try {
            local = refine_units(job, m, dir, [&](std::uint64_t& u) { return queue.take(u); });
        } catch (...) {
            failure = std::current_exception();
        }
    });
    mpi::serve_units(queue, ranks);
    worker.join();
    if (failure) std::rethrow_exception(failure);
    return local;
}

void print_report(const cli::RefineCommand& o, const std::vector<RankStats>& stats, std::uint64_t pending,
                  std::uint64_t replaced, double seconds) {
    const std::string& dir = o.job.output;
    const TetsReader dataset(dir);  // complete, every part belongs: or this throws
    const TetsSummary& s = dataset.summary();
    std::printf("%s: %llu leaves in %zu parts, digest %s; %llu units refined on %zu ranks in %.3f s (%llu kept",
                dir.c_str(), static_cast<unsigned long long>(s.tet_count), dataset.parts().size(),
                hex_digest(s.digest).c_str(), static_cast<unsigned long long>(pending), stats.size(), seconds,
                static_cast<unsigned long long>(dataset.parts().size() - pending));
    if (replaced) std::printf(", %llu found damaged or foreign and refined again", static_cast<unsigned long long>(replaced));
    std::printf(")\n");
    for (std::size_t r = 0; r < stats.size(); ++r)
        std::printf("  rank %zu: %.0f units, %.0f leaves in %.3f s (%.2f million leaves/s), %.1f MB\n", r,
                    stats[r].units, stats[r].leaves, stats[r].seconds,
                    stats[r].seconds > 0 ? stats[r].leaves / stats[r].seconds * 1e-6 : 0.0, stats[r].bytes * 1e-6);
}

int run_refine(CLI::App* cmd, cli::RefineCommand& o, cli::Context& context, int rank, int ranks) {
    if (!names_dataset(o.job.output))
        throw CLI::ValidationError("-o", "tetstream-mpi writes a dataset: give -o a directory (a name without an "
                                         "extension); tetstream merge makes one file of it");
    if (!o.shard.empty() || !o.chunk_range.empty())
        throw CLI::ValidationError("--shard", "the ranks share the units among themselves: --shard and --chunks "
                                              "are for tetstream refine");
    if (rank != 0) context.quiet = true;
    cli::finish_refine_options(cmd, o, context);
    const auto start = std::chrono::steady_clock::now();
    const PreparedRefineJob job = prepare_refine_job(o.job);
    std::vector<std::uint64_t> pending;
    std::uint64_t replaced = 0;
    const DatasetManifest m = plan_and_check(job, o, rank, ranks, pending, replaced);
    const RefineJobResult r = rank == 0 ? refine_on_rank0(job, m, o.job.output, pending, ranks)
                                        : refine_units(job, m, o.job.output, mpi::request_unit);
    const RankStats mine{double(r.output.chunk_count), double(r.counters.leaves), r.seconds, double(r.output_bytes)};
    std::vector<RankStats> stats(static_cast<std::size_t>(ranks));
    MPI_Gather(&mine, 4, MPI_DOUBLE, stats.data(), 4, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (rank == 0) {
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        print_report(o, stats, pending.size(), replaced, seconds);
        if (!context.report_path.empty()) {
            cli::json report = cli::refine_report_json(o.job, job.description(), r);
            report.erase("chunks");
            cli::json per_rank = cli::json::array();
            for (const RankStats& s : stats)
                per_rank.push_back({{"units", s.units}, {"leaves", s.leaves}, {"seconds", s.seconds}, {"bytes", s.bytes}});
            report["mpi"] = {{"ranks", ranks}, {"units_refined", pending.size()}, {"units_total", m.units.size()},
                             {"seconds", seconds}, {"per_rank", per_rank}};
            cli::write_report(context.report_path, report, "mpi refine");
        }
    }
    return 0;
}

/// Bytes from this rank to rank 0, in messages of at most 1 GiB (MPI counts are ints).
void send_bytes(const std::vector<unsigned char>& bytes) {
    std::uint64_t size = bytes.size();
    MPI_Send(&size, 1, MPI_UINT64_T, 0, kShareTag, MPI_COMM_WORLD);
    for (std::uint64_t at = 0; at < size; at += kMessageBytes)
        MPI_Send(bytes.data() + at, static_cast<int>(std::min(kMessageBytes, size - at)), MPI_BYTE, 0, kShareTag,
                 MPI_COMM_WORLD);
}

std::vector<unsigned char> receive_bytes(int from) {
    std::uint64_t size = 0;
    MPI_Recv(&size, 1, MPI_UINT64_T, from, kShareTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    std::vector<unsigned char> bytes(size);
    for (std::uint64_t at = 0; at < size; at += kMessageBytes)
        MPI_Recv(bytes.data() + at, static_cast<int>(std::min(kMessageBytes, size - at)), MPI_BYTE, from, kShareTag,
                 MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    return bytes;
}

/// tetstream-mpi verify: rank r checks share r of the leaf chunks (about
/// 1/K of the leaves, verify_shares.h) on all its cores; the shares go to
/// rank 0, which merges them and reports. The report is a single process's
/// for any K, but for the order of the errors and the peak of open faces.
int run_verify(cli::VerifyCommand& o, cli::Context& context, int rank, int ranks) {
    if (rank != 0) context.quiet = true;
    cli::finish_verify_options(o, context);
    const VerifyOptions& options = o.options;
    const auto start = std::chrono::steady_clock::now();
    std::pair<std::uint64_t, std::uint64_t> chunks;
    {
        const TetsReader leaves(options.input);
        chunks = verify_share_chunks(leaves, static_cast<std::uint64_t>(rank), static_cast<std::uint64_t>(ranks));
    }
    VerifyShare share = verify_share(options, chunks.first, chunks.second);
    const RankStats mine{double(chunks.second - chunks.first), double(share.leaves()),
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 0.0};
    std::vector<RankStats> stats(static_cast<std::size_t>(ranks));
    MPI_Gather(&mine, 4, MPI_DOUBLE, stats.data(), 4, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (rank != 0) {
        send_bytes(share.bytes());
        int ok = 0;
        MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
        return ok ? 0 : 1;
    }
    std::vector<VerifyShare> shares;
    shares.push_back(std::move(share));
    for (int r = 1; r < ranks; ++r) {
        const std::vector<unsigned char> bytes = receive_bytes(r);
        shares.push_back(VerifyShare::from_bytes(bytes.data(), bytes.size(), "the share of rank " + std::to_string(r)));
    }
    const VerifyReport report = merge_verify_shares(options, shares);
    int ok = report.ok ? 1 : 0;
    MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    cli::print_verify_report(options, report);
    std::printf("  checked on %d ranks in %.3f s\n", ranks, seconds);
    for (std::size_t r = 0; r < stats.size(); ++r)
        std::printf("  rank %zu: chunks %.0f, %.0f leaves in %.3f s (%.2f million leaves/s)\n", r, stats[r].units,
                    stats[r].leaves, stats[r].seconds,
                    stats[r].seconds > 0 ? stats[r].leaves / stats[r].seconds * 1e-6 : 0.0);
    if (!context.report_path.empty()) {
        cli::json json = cli::verify_report_json(options, report);
        cli::json per_rank = cli::json::array();
        for (const RankStats& s : stats)
            per_rank.push_back({{"chunks", s.units}, {"leaves", s.leaves}, {"seconds", s.seconds}});
        json["mpi"] = {{"ranks", ranks}, {"seconds", seconds}, {"per_rank", per_rank}};
        cli::write_report(context.report_path, json, "mpi verify");
    }
    return ok ? 0 : 1;
}

/// Rank 0's report of an export: the totals, then each rank's pieces
/// (`per_rank`: pieces, points, tetrahedra, shared points, seconds a rank).
void report_export(const ExportOptions& o, const cli::Context& context, const PvtuPlan& plan, unsigned threads,
                   const std::vector<double>& per_rank, double seconds) {
    const std::size_t ranks = per_rank.size() / 5;
    ExportReport total;
    total.threads = threads;
    total.pieces = plan.names.size();
    for (std::size_t q = 0; q < ranks; ++q) {
        total.points += static_cast<std::uint64_t>(per_rank[5 * q + 1]);
        total.tetrahedra += static_cast<std::uint64_t>(per_rank[5 * q + 2]);
        total.shared_points += static_cast<std::uint64_t>(per_rank[5 * q + 3]);
    }
    cli::print_export_report(o, total);
    std::printf("  written on %zu ranks in %.3f s\n", ranks, seconds);
    cli::json json_ranks = cli::json::array();
    for (std::size_t q = 0; q < ranks; ++q) {
        const double* s = &per_rank[5 * q];
        std::printf("  rank %zu: %.0f pieces, %.0f tetrahedra in %.3f s (%.2f million a second)\n", q, s[0], s[2], s[4],
                    s[4] > 0 ? s[2] / s[4] * 1e-6 : 0.0);
        json_ranks.push_back({{"pieces", s[0]}, {"points", s[1]}, {"tetrahedra", s[2]}, {"seconds", s[4]}});
    }
    if (context.report_path.empty()) return;
    cli::json json = cli::export_report_json(o, total);
    json["mpi"] = {{"ranks", ranks}, {"seconds", seconds}, {"per_rank", json_ranks}};
    cli::write_report(context.report_path, json, "mpi export");
}

/// tetstream-mpi export IN -o OUT.pvtu: rank r writes share r of the
/// pieces (a dataset's parts, about 1/K of the leaves), each a temporary,
/// and rank 0 the index; once every rank has written, the pieces take their
/// names, then the index: no reader sees an index whose pieces are missing.
int run_export(ExportOptions& o, cli::Context& context, int rank, int ranks) {
    std::string ext = std::filesystem::path(o.output).extension().string();
    for (char& ch : ext)
        ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ext != ".pvtu")
        throw CLI::ValidationError(
            "-o",
            "tetstream-mpi export writes a .pvtu, a piece a part written by the ranks; "
            "tetstream export writes .vtu, .vtkhdf (one file, a partition a part), .msh and .mesh");
    if (rank != 0) context.quiet = true;
    cli::finish_export_options(o, context);
    const auto start = std::chrono::steady_clock::now();
    const PvtuPlan plan = plan_pvtu(o);
    const auto [first, end] =
        contiguous_share(plan.tetrahedra, static_cast<std::uint64_t>(rank), static_cast<std::uint64_t>(ranks));
    PvtuShare mine = write_pvtu_pieces(o, plan, first, end);
    std::unique_ptr<AtomicOutputFile> index;
    if (rank == 0) index = write_pvtu_index(o, plan);
    MPI_Barrier(MPI_COMM_WORLD);  // every piece and the index written
    for (const auto& piece : mine.pieces)
        piece->commit();
    MPI_Barrier(MPI_COMM_WORLD);  // every piece under its name
    if (index) index->commit();
    const ExportReport& r = mine.report;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double stats[5] = {double(r.pieces), double(r.points), double(r.tetrahedra), double(r.shared_points), seconds};
    std::vector<double> all(5 * static_cast<std::size_t>(ranks));
    MPI_Gather(stats, 5, MPI_DOUBLE, all.data(), 5, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (rank == 0) report_export(o, context, plan, r.threads, all, seconds);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
    int rank = 0, ranks = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    if (provided < MPI_THREAD_SERIALIZED) abort_job(rank, "this MPI library does not allow calls from a worker thread");
    if (rank != 0 && !std::freopen("/dev/null", "w", stdout)) abort_job(rank, "cannot silence stdout");

    CLI::App app{"tetstream-mpi: refine into a dataset, verify or export one, on the ranks of an MPI job (docs/cluster.md)"};
    app.set_version_flag("--version", std::string("tetstream-mpi ") + TETSTREAM_VERSION);
    app.require_subcommand(1);
    cli::Context context;
    std::string line;
    for (int i = 0; i < argc; ++i)
        line += (i ? " " : "") + std::string(argv[i]);
    context.generator = std::string("tetstream-mpi ") + TETSTREAM_VERSION + " on " + std::to_string(ranks) +
                        " ranks: " + line;
    CLI::App* cmd = app.add_subcommand("refine", "Refine a .tets file (or dataset) into a dataset directory");
    cli::RefineCommand o;
    cli::add_refine_options(cmd, o);
    context.add_common(cmd);
    CLI::App* verify = app.add_subcommand("verify", "Check, out of core, that a dataset (or .tets file) is a "
                                                    "conforming mesh: each rank a share of its chunks");
    cli::VerifyCommand v;
    cli::add_verify_options(verify, v);
    context.add_common(verify);
    CLI::App* exporting = app.add_subcommand("export", "Write a dataset (or .tets file) as a .pvtu: each rank a "
                                                       "share of its pieces");
    ExportOptions x;
    cli::add_export_options(exporting, x);
    context.add_common(exporting);
    int status = 0;
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        status = rank == 0 ? app.exit(e) : (e.get_exit_code() != 0);
        MPI_Finalize();
        return status;
    }
    remove_temporaries_on_signals();
    try {
        status = verify->parsed()      ? run_verify(v, context, rank, ranks)
                 : exporting->parsed() ? run_export(x, context, rank, ranks)
                                       : run_refine(cmd, o, context, rank, ranks);
    } catch (const CLI::Error& e) {
        if (rank == 0) app.exit(e);
        MPI_Finalize();
        return 1;
    } catch (const std::exception& e) {
        abort_job(rank, e.what());
    }
    MPI_Finalize();
    return status;
}

// tetstream-mpi — the MPI driver: `mpirun -np K tetstream-mpi refine IN -o DIR
// [options]` refines a job into a dataset (stream/dataset_job.h) on K ranks.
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

#include <chrono>
#include <cstdio>
#include <exception>
#include <thread>

#include "cli.h"
#include "report_json.h"
#include "refine_options.h"
#include "tetstream/stream/atomic_file.h"
#include "tetstream/stream/dataset_job.h"
#include "unit_handout.h"

namespace {

using namespace tetstream;

struct RankStats {
    double units = 0, leaves = 0, seconds = 0, bytes = 0;
};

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

}  // namespace

int main(int argc, char** argv) {
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
    int rank = 0, ranks = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    if (provided < MPI_THREAD_SERIALIZED) abort_job(rank, "this MPI library does not allow calls from a worker thread");
    if (rank != 0 && !std::freopen("/dev/null", "w", stdout)) abort_job(rank, "cannot silence stdout");

    CLI::App app{"tetstream-mpi: a refinement into a dataset on the ranks of an MPI job (docs/cluster.md)"};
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
        status = run_refine(cmd, o, context, rank, ranks);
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

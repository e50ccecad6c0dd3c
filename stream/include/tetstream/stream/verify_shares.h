// tetstream — verify in shares: the check of a leaf file (or dataset) split
// into contiguous ranges of its chunks, each checked on its own (another
// process, another node), and the shares merged into one report.
//
// A share checks everything its chunks settle alone: each chunk's leaves,
// keys and faces (on every core, chunk_pipeline.h), the faces matched
// between its chunks, and the coverage of the input chunks whose leaves all
// lie in it. What it cannot settle travels, as bytes, to the merge: the
// faces still waiting for a twin, each chunk's volume, the quality
// histogram, and the leaves of the input chunks at its two ends, which the
// shares before and after it may hold too. The merge matches the waiting
// faces across shares, replays those leaves into the coverage of their input
// chunks, and checks the boundary against the input: the same report, figure
// for figure and to the bit, for any number of shares and threads, but for
// the peak of faces waiting (a share's own) and the order of the errors
// (share by share, then the merge's).
//
// verify_mesh (mesh_jobs.h) is one share and its merge; the MPI driver
// (stream/mpi/) runs a share a rank and merges on rank 0.
//
// Contract: shares are given to the merge in chunk order, covering the
// file's chunks [0, chunk_count) without gap or overlap (checked), each
// made with the same options. Thread safety: independent calls on
// different shares may run at once; a share is used by one thread at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "tetstream/stream/mesh_jobs.h"

namespace tetstream {

/// What one share of a verify found and what it left to the merge.
class VerifyShare {
public:
    VerifyShare();
    VerifyShare(VerifyShare&&) noexcept;
    VerifyShare& operator=(VerifyShare&&) noexcept;
    ~VerifyShare();

    std::uint64_t first_chunk() const;
    std::uint64_t end_chunk() const;
    std::uint64_t leaves() const;

    /// The share as bytes, for another process of the same build.
    std::vector<unsigned char> bytes() const;
    /// A share from bytes(); throws FormatError naming `origin` (a rank,
    /// a file) if they are cut short or not a share.
    static VerifyShare from_bytes(const unsigned char* data, std::size_t size, const std::string& origin);

    struct State;  ///< verify.cpp's

private:
    explicit VerifyShare(std::unique_ptr<State> state);
    std::unique_ptr<State> state_;
    friend VerifyShare verify_share(const VerifyOptions&, std::uint64_t, std::uint64_t);
    friend VerifyReport merge_verify_shares(const VerifyOptions&, const std::vector<VerifyShare>&);
};

/// Share i of n of a leaf file's chunks: contiguous, about 1/n of its
/// leaves each by the chunk table (a chunk is never split, so a share may
/// be empty when n exceeds the chunks).
std::pair<std::uint64_t, std::uint64_t> verify_share_chunks(const TetsReader& leaves, std::uint64_t i,
                                                            std::uint64_t n);

/// The checks of leaf chunks [first, end) of options.input (clipped to its
/// chunks), with options' reference, range and threads; progress counts the
/// share's chunks.
VerifyShare verify_share(const VerifyOptions& options, std::uint64_t first, std::uint64_t end);

/// The report of the shares, given in chunk order.
VerifyReport merge_verify_shares(const VerifyOptions& options, const std::vector<VerifyShare>& shares);

}  // namespace tetstream

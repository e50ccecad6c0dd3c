// Tests of stream/verify_shares.h: a verify split into shares of a file's
// chunks, checked apart and merged, gives one run's report, whatever the
// split, through bytes too; shares that do not fit together are refused.
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>

#include "stream_check.h"
#include "tetstream/stream/refine_job.h"
#include "tetstream/stream/verify_shares.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

/// Leaves in pieces of 64 KiB, so that an input chunk's leaves span several
/// leaf chunks and shares split input chunks between them.
test::RefinedBox leaves_in_pieces(const fs::path& dir) {
    return test::refined_box(dir, 0.02, 5, 64 << 10);
}

VerifyReport in_shares(const VerifyOptions& o, std::uint64_t n, bool through_bytes) {
    const TetsReader leaves(o.input);
    std::vector<VerifyShare> shares;
    for (std::uint64_t i = 0; i < n; ++i) {
        const auto [first, end] = verify_share_chunks(leaves, i, n);
        VerifyShare share = verify_share(o, first, end);
        if (through_bytes) {
            const std::vector<unsigned char> bytes = share.bytes();
            share = VerifyShare::from_bytes(bytes.data(), bytes.size(), "share " + std::to_string(i));
        }
        shares.push_back(std::move(share));
    }
    return merge_verify_shares(o, shares);
}

void check_same_by_shares(const VerifyReport& a, const VerifyReport& b) {
    test::check_same_report(a, b, false);  // errors come share by share
}

}  // namespace

TEST_CASE("verify_shares: any split into shares, through bytes or not, gives one run's report",
          "[stream][verify_shares]") {
    const auto dir = test::work_dir("verify_shares_split");
    const test::RefinedBox files = leaves_in_pieces(dir);
    const TetsReader leaves(files.leaves);
    REQUIRE(leaves.chunk_count() > 12);
    REQUIRE(leaves.summary().source_chunk_count < leaves.chunk_count());  // input chunks span leaf chunks
    VerifyOptions o;
    o.input = files.leaves;
    o.reference = files.box;
    o.threads = 2;
    const VerifyReport one = verify_mesh(o);
    REQUIRE(one.ok);
    REQUIRE(one.covered_tets == 6 * 6 * 6 * 6);
    for (std::uint64_t n : {1u, 2u, 3u, 7u, 13u}) {
        for (bool through_bytes : {false, true}) {
            INFO(n << " shares" << (through_bytes ? ", through bytes" : ""));
            check_same_by_shares(in_shares(o, n, through_bytes), one);
        }
    }
    // More shares than chunks: some are empty, the report the same.
    check_same_by_shares(in_shares(o, leaves.chunk_count() + 3, true), one);

    // The shares' leaves add up, each about 1/n of them.
    std::uint64_t total = 0, largest = 0;
    for (std::uint64_t i = 0; i < 4; ++i) {
        const auto [first, end] = verify_share_chunks(leaves, i, 4);
        std::uint64_t n = 0;
        for (std::uint64_t k = first; k < end; ++k)
            n += leaves.index()[k].tet_count;
        total += n;
        largest = std::max(largest, n);
    }
    CHECK(total == leaves.summary().tet_count);
    CHECK(largest < total / 2);
}

TEST_CASE("verify_shares: a damaged file fails with the same errors for any split",
          "[stream][verify_shares]") {
    const auto dir = test::work_dir("verify_shares_damaged");
    const test::RefinedBox files = leaves_in_pieces(dir);
    const std::string damaged = (dir / "damaged.tets").string();
    test::rewrite_chunks(files.leaves, damaged, [&](std::uint64_t k, ChunkData& c) {
        if (k % 4 == 1) std::swap(c.tets[1].v[0], c.tets[1].v[1]);  // inverted, faces on the wrong side
        if (k % 5 == 2) c.tets.pop_back();                            // a hole, a volume short
    });
    VerifyOptions o;
    o.input = damaged;
    o.reference = files.box;
    o.max_reported = 100000;
    const VerifyReport one = verify_mesh(o);
    REQUIRE_FALSE(one.ok);
    REQUIRE(one.errors.size() == one.errors_total);
    for (std::uint64_t n : {2u, 5u}) {
        INFO(n << " shares");
        check_same_by_shares(in_shares(o, n, true), one);
    }
}

TEST_CASE("verify_shares: shares that do not fit together, or bytes that are not a share, are refused",
          "[stream][verify_shares]") {
    const auto dir = test::work_dir("verify_shares_refused");
    const test::RefinedBox files = leaves_in_pieces(dir);
    VerifyOptions o;
    o.input = files.leaves;
    const TetsReader leaves(files.leaves);
    const auto [a0, a1] = verify_share_chunks(leaves, 0, 3);
    const auto [b0, b1] = verify_share_chunks(leaves, 1, 3);
    const auto [c0, c1] = verify_share_chunks(leaves, 2, 3);
    CHECK(a1 == b0);
    CHECK(b1 == c0);
    CHECK(c1 == leaves.chunk_count());
    std::vector<VerifyShare> gap;
    gap.push_back(verify_share(o, a0, a1));
    gap.push_back(verify_share(o, c0, c1));
    CHECK_THROWS_WITH(merge_verify_shares(o, gap), Catch::Contains("do not follow one another"));
    std::vector<VerifyShare> short_of_end;
    short_of_end.push_back(verify_share(o, a0, a1));
    CHECK_THROWS_WITH(merge_verify_shares(o, short_of_end), Catch::Contains("the shares end at chunk"));
    CHECK_THROWS_AS(verify_share_chunks(leaves, 3, 3), SettingError);

    const std::vector<unsigned char> bytes = verify_share(o, b0, b1).bytes();
    for (std::size_t cut : {std::size_t(0), std::size_t(7), bytes.size() / 2, bytes.size() - 1})
        CHECK_THROWS_WITH(VerifyShare::from_bytes(bytes.data(), cut, "rank 1"),
                          Catch::Contains("rank 1") && Catch::Contains("not the bytes of a verify share"));
    std::vector<unsigned char> longer = bytes;
    longer.push_back(0);
    CHECK_THROWS_AS(VerifyShare::from_bytes(longer.data(), longer.size(), "rank 1"), FormatError);
    const VerifyShare back = VerifyShare::from_bytes(bytes.data(), bytes.size(), "rank 1");
    CHECK(back.first_chunk() == b0);
    CHECK(back.end_chunk() == b1);
}

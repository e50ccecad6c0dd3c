// ExternalSorter: records beyond its budget come out as std::sort would give
// them, through runs and merge passes, with nothing left on disk.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <random>
#include <tuple>
#include <vector>

#include "stream_check.h"
#include "tetstream/stream/external_sort.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

struct KeyedRecord {
    std::uint64_t key, index;
    double payload;
};
struct ByKeyThenIndex {
    bool operator()(const KeyedRecord& a, const KeyedRecord& b) const {
        return std::tie(a.key, a.index) < std::tie(b.key, b.index);
    }
};
struct ByKey {
    bool operator()(const KeyedRecord& a, const KeyedRecord& b) const { return a.key < b.key; }
};

/// `n` records with keys in [0, keys): many equal keys where keys < n.
std::vector<KeyedRecord> random_records(std::uint64_t n, std::uint64_t keys, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<KeyedRecord> records(n);
    for (std::uint64_t i = 0; i < n; ++i)
        records[i] = {rng() % keys, i, double(rng() % 1000) / 7.0};
    return records;
}

struct Sorted {
    std::vector<KeyedRecord> records;
    std::uint64_t size = 0, runs = 0;
    unsigned passes = 0;
};

template <class Less>
Sorted sort_externally(const fs::path& dir, const std::vector<KeyedRecord>& in, std::size_t memory_records) {
    ExternalSorter<KeyedRecord, Less> sorter(dir.string(), "sort test", memory_records * sizeof(KeyedRecord));
    for (const KeyedRecord& r : in)
        sorter.push(r);
    sorter.finish();
    Sorted out;
    KeyedRecord r;
    while (sorter.next(r))
        out.records.push_back(r);
    out.size = sorter.size();
    out.runs = sorter.runs();
    out.passes = sorter.merge_passes();
    return out;
}

bool same(const KeyedRecord& a, const KeyedRecord& b) {
    return a.key == b.key && a.index == b.index && a.payload == b.payload;
}

}  // namespace

TEST_CASE("external_sort: beyond its budget, the records come out as std::sort gives them", "[stream][external_sort]") {
    const fs::path dir = test::work_dir("external_sort_order");
    // 64 records a budget, so 100,003 records make 1,563 runs: more than
    // the budget's fan-in of 15, so merge passes come before the last merge.
    const std::size_t memory = GENERATE(64, 1000, 1 << 16, 1 << 18);
    const auto in = random_records(100003, GENERATE(50, 1u << 30), 7);
    const Sorted out = sort_externally<ByKeyThenIndex>(dir, in, memory);
    auto expected = in;
    std::sort(expected.begin(), expected.end(), ByKeyThenIndex{});
    CHECK(out.size == in.size());
    CHECK(std::equal(out.records.begin(), out.records.end(), expected.begin(), expected.end(), same));
    // A run is what the budget holds. A merge reads 15 runs at once (the
    // budget in sixteen blocks, one to write through): 1,563 runs take two
    // passes before the last merge, 101 take one, 2 none.
    const std::uint64_t runs = memory >= in.size() ? 0 : (in.size() + memory - 1) / memory;
    CHECK(out.runs == runs);
    CHECK(out.passes == (runs > 15 * 15 ? 2u : runs > 15 ? 1u : 0u));
    // The scratch files were unlinked when made: nothing is in the directory.
    CHECK(fs::is_empty(dir));
}

TEST_CASE("external_sort: records equal under the order all come out, in order of it", "[stream][external_sort]") {
    const fs::path dir = test::work_dir("external_sort_ties");
    const auto in = random_records(20000, 13, 11);
    auto out = sort_externally<ByKey>(dir, in, 100).records;
    CHECK(std::is_sorted(out.begin(), out.end(), ByKey{}));
    // The same records, each once.
    std::sort(out.begin(), out.end(), ByKeyThenIndex{});
    auto expected = in;
    std::sort(expected.begin(), expected.end(), ByKeyThenIndex{});
    CHECK(std::equal(out.begin(), out.end(), expected.begin(), expected.end(), same));
}

TEST_CASE("external_sort: no records, and a budget too small, are handled", "[stream][external_sort]") {
    const fs::path dir = test::work_dir("external_sort_edges");
    ExternalSorter<KeyedRecord, ByKeyThenIndex> empty(dir.string(), "empty", 1 << 20);
    empty.finish();
    KeyedRecord r;
    CHECK_FALSE(empty.next(r));
    CHECK(empty.runs() == 0);
    using Sorter = ExternalSorter<KeyedRecord, ByKey>;
    CHECK_THROWS_AS(Sorter(dir.string(), "tiny", 63 * sizeof(KeyedRecord)), SettingError);
    CHECK_THROWS_WITH(Sorter(dir.string(), "tiny", 10), Catch::Contains("tiny") && Catch::Contains("64 records"));
    // A run is written only when the budget is full: the 65th record finds
    // no directory for it.
    Sorter nowhere((dir / "missing").string(), "nowhere", 64 * sizeof(KeyedRecord));
    for (int i = 0; i < 64; ++i)
        nowhere.push({});
    CHECK_THROWS_AS(nowhere.push({}), IoError);
}

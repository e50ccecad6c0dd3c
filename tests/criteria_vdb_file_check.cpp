// Tests of criteria/vdb_file_check.h and the grid loading over it
// (grid_set.h): every grid type the docs name loads, in every compression
// OpenVDB writes; damaged, truncated and hostile files are GridErrors that
// name the file, before OpenVDB allocates by their lengths.
#include <openvdb/openvdb.h>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "stream_check.h"
#include "tetstream/criteria/grid_set.h"
#include "tetstream/criteria/vdb_file_check.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

template <class GridT>
typename GridT::Ptr ball(const std::string& name, typename GridT::ValueType inside,
                         typename GridT::ValueType background) {
    openvdb::initialize();
    auto g = GridT::create(background);
    g->setTransform(openvdb::math::Transform::createLinearTransform(0.05));
    auto acc = g->getAccessor();
    for (int i = -12; i <= 12; ++i)
        for (int j = -12; j <= 12; ++j)
            for (int k = -12; k <= 12; ++k)
                if (i * i + j * j + k * k < 100) acc.setValue(openvdb::Coord(i, j, k), inside);
    g->fill(openvdb::CoordBBox(openvdb::Coord(64), openvdb::Coord(127)), inside);  // a tile too
    g->setName(name);
    return g;
}

openvdb::GridPtrVec all_types() {
    return {ball<openvdb::FloatGrid>("f", 1.5f, 0.f), ball<openvdb::DoubleGrid>("d", 2.5, 0.0),
            ball<openvdb::Vec3SGrid>("vs", openvdb::Vec3s(1, 2, 3), openvdb::Vec3s(0.f)),
            ball<openvdb::Vec3DGrid>("vd", openvdb::Vec3d(4, 5, 6), openvdb::Vec3d(0.0)),
            ball<openvdb::Int32Grid>("labels", 7, 0)};
}

std::string write(const fs::path& path, const openvdb::GridPtrVec& grids, std::uint32_t compression,
                  bool as_halves = false) {
    for (const auto& g : grids)
        g->setSaveFloatAsHalf(as_halves);
    openvdb::io::File file(path.string());
    file.setCompression(compression);
    file.write(grids);
    file.close();
    return path.string();
}

/// Loading `path` either succeeds or is a GridError naming the file.
bool loads_or_names_the_file(const std::string& path) {
    try {
        GridSet g;
        g.load(path);
        return true;
    } catch (const GridError& e) {
        INFO(e.what());
        CHECK(std::string(e.what()).rfind(path, 0) == 0);
        return false;
    }
}

}  // namespace

TEST_CASE("vdb_file_check: every grid type the docs name loads, in every compression and as halves",
          "[criteria][vdb]") {
    const auto dir = test::work_dir("vdb_types");
    using openvdb::io::COMPRESS_ACTIVE_MASK, openvdb::io::COMPRESS_BLOSC, openvdb::io::COMPRESS_ZIP;
    for (const std::uint32_t c : {0u, unsigned(COMPRESS_ZIP), unsigned(COMPRESS_ACTIVE_MASK),
                                  unsigned(COMPRESS_ZIP | COMPRESS_ACTIVE_MASK),
                                  unsigned(COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK)})
        for (const bool halves : {false, true}) {
            INFO("compression " << c << (halves ? ", halves" : ""));
            const std::string path = write(dir / "all.vdb", all_types(), c, halves);
            const auto entries = check_vdb_file(path);
            REQUIRE(entries.size() == 5);
            CHECK(entries[2].value_type == "vec3s");
            CHECK(entries[2].supported);
            CHECK(entries[2].half_float == halves);
            CHECK(entries[4].value_type == "int32");
            CHECK_FALSE(entries[4].supported);
            GridSet grids;
            grids.load(path);  // the whole file: the int32 grid is skipped, not read
            REQUIRE(grids.fields().size() == 4);
            const auto& vs = grids.fields()[grids.find("vs", FieldKind::vector, "test")];
            CHECK(vs.vector->tree().getValue(openvdb::Coord(1, 2, 3)) == openvdb::Vec3d(1, 2, 3));
            CHECK(vs.vector->tree().getValue(openvdb::Coord(100, 100, 100)) == openvdb::Vec3d(1, 2, 3));
            CHECK(vs.vector->activeVoxelCount() == ball<openvdb::Vec3SGrid>("x", {}, {})->activeVoxelCount());
            const auto& d = grids.fields()[grids.find("d", FieldKind::scalar, "test")];
            CHECK(d.scalar->tree().getValue(openvdb::Coord(0)) == 2.5);
            CHECK(d.max_value == 2.5);
            CHECK_THROWS_WITH(GridSet{}.load(path + ":labels"), Catch::Contains("value type int32 is not supported"));
        }
}

TEST_CASE("vdb_file_check: grids of any number of leaves load (the delayed-load arrays raw, padded or blosc'd)",
          "[criteria][vdb]") {
    const auto dir = test::work_dir("vdb_leaf_counts");
    openvdb::initialize();
    for (int leaves : {1, 5, 6, 7, 8, 15, 16, 17, 40, 64, 127, 128, 129, 300}) {
        auto g = openvdb::FloatGrid::create(0.f);
        for (int i = 0; i < leaves; ++i)
            g->tree().setValue(openvdb::Coord(8 * (i % 17), 8 * (i / 17), 0), 1.f);
        g->setName("g");
        REQUIRE(g->tree().leafCount() == openvdb::Index32(leaves));
        const std::string path = write(dir / "g.vdb", {g}, openvdb::io::COMPRESS_BLOSC |
                                                              openvdb::io::COMPRESS_ACTIVE_MASK);
        INFO(leaves << " leaves");
        CHECK(check_vdb_file(path).at(0).leaves == std::uint64_t(leaves));
        GridSet grids;
        CHECK_NOTHROW(grids.load(path));
    }
}

TEST_CASE("vdb_file_check: a file cut anywhere is a GridError naming the file, before OpenVDB reads it",
          "[criteria][vdb]") {
    const auto dir = test::work_dir("vdb_truncated");
    const std::string whole = test::file_bytes(
        write(dir / "whole.vdb", all_types(), openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK));
    const std::string cut = (dir / "cut.vdb").string();
    std::size_t cuts = 0;
    for (std::size_t n = 0; n < whole.size(); n += 1 + n / 40) {
        test::write_file(cut, whole.substr(0, n));
        INFO("cut at byte " << n << " of " << whole.size());
        CHECK_THROWS_AS(check_vdb_bytes(whole.substr(0, n), "cut"), GridError);
        CHECK_FALSE(loads_or_names_the_file(cut));
        ++cuts;
    }
    CHECK(cuts > 100);
    const auto r = test::run(test::cli() + " grid info " + cut);
    CHECK(r.status != 0);
    CHECK_THAT(r.output, Catch::Contains(cut) && Catch::Contains("truncated or damaged"));
}

TEST_CASE("vdb_file_check: damaged lengths, counts and flags are refused by the check, with the byte",
          "[criteria][vdb]") {
    const auto dir = test::work_dir("vdb_damaged");
    const std::string path = write(dir / "f.vdb", {ball<openvdb::FloatGrid>("f", 1.f, 0.f)},
                                   openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
    const std::string whole = test::file_bytes(path);
    // Each byte in turn set to 0xFF (a huge length, count or size where it
    // falls on one): the check refuses it or OpenVDB reads a whole grid.
    // Either way, no other exception, and nothing OpenVDB says unwrapped.
    std::size_t refused = 0, tried = 0;
    for (std::size_t at = 0; at < whole.size(); at += 1 + at / 200) {
        std::string bad = whole;
        if (bad[at] == '\xFF') continue;
        bad[at] = '\xFF';
        const std::string damaged = (dir / "damaged.vdb").string();
        test::write_file(damaged, bad);
        INFO("byte " << at);
        refused += loads_or_names_the_file(damaged) ? 0 : 1;
        ++tried;
    }
    CHECK(refused > tried / 4);
    // The header's grid count, a name's length and the magic.
    std::string bad = whole;
    bad[0] = 'X';
    CHECK_THROWS_WITH(check_vdb_bytes(bad, "m.vdb"), Catch::Contains("m.vdb") && Catch::Contains("not an OpenVDB"));
    bad = whole;
    bad[8] = char(200);  // format version 200
    CHECK_THROWS_WITH(check_vdb_bytes(bad, "v.vdb"), Catch::Contains("format version 200"));
}

TEST_CASE("vdb_file_check: a NaN or an infinity anywhere in a grid is an error naming the grid",
          "[criteria][vdb]") {
    const auto dir = test::work_dir("vdb_nan");
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    auto voxel = ball<openvdb::DoubleGrid>("phi", 1.0, 0.0);
    voxel->tree().setValueOff(openvdb::Coord(30, 0, 0), nan);  // an inactive voxel
    auto tile = ball<openvdb::DoubleGrid>("phi", 1.0, 0.0);
    tile->fill(openvdb::CoordBBox(openvdb::Coord(256), openvdb::Coord(383)), inf);
    auto vec = ball<openvdb::Vec3SGrid>("D", openvdb::Vec3s(1.f), openvdb::Vec3s(0.f));
    vec->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(0.f, std::nanf(""), 0.f));
    auto background = ball<openvdb::FloatGrid>("bg", 1.f, std::numeric_limits<float>::infinity());
    for (const auto& [grid, what] : {std::pair{openvdb::GridBase::Ptr(voxel), "voxel (30, 0, 0)"},
                                     std::pair{openvdb::GridBase::Ptr(tile), "voxel (256, 256, 256)"},
                                     std::pair{openvdb::GridBase::Ptr(vec), "voxel (0, 0, 0)"},
                                     std::pair{openvdb::GridBase::Ptr(background), "background"}}) {
        const std::string path = write(dir / (grid->getName() + ".vdb"), {grid}, openvdb::io::COMPRESS_ZIP);
        CHECK_THROWS_WITH(GridSet{}.load(path), Catch::Contains(path + ":" + grid->getName()) &&
                                                    Catch::Contains(what) && Catch::Contains("not finite"));
    }
}

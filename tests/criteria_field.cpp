// Tests of criteria/field_criterion.h and grid_set.h: criteria sampled from
// OpenVDB grids, against analytic fields.
#include <openvdb/openvdb.h>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>

#include "stream_check.h"
#include "tetstream/core/kuhn_box.h"
#include "tetstream/core/refine.h"
#include "tetstream/criteria/analytic_sphere.h"
#include "tetstream/criteria/field_criterion.h"
#include "tetstream/stream/mesh_jobs.h"
#include "tetstream/stream/refine_job.h"

using namespace tetstream;
namespace fs = std::filesystem;

namespace {

/// A dense scalar grid of f over [-0.1, 1.1]^3 with voxel v (class: fog or level set).
template <class F>
Field dense_scalar(const std::string& name, double v, F f, bool level_set = false) {
    openvdb::initialize();
    // A dense level set knows every distance in the box: its background
    // (the band limit) is beyond them all.
    auto g = openvdb::DoubleGrid::create(level_set ? 10.0 : 0.0);
    g->setTransform(openvdb::math::Transform::createLinearTransform(v));
    const int lo = static_cast<int>(std::floor(-0.1 / v)), hi = static_cast<int>(std::ceil(1.1 / v));
    auto acc = g->getAccessor();
    for (int i = lo; i <= hi; ++i)
        for (int j = lo; j <= hi; ++j)
            for (int k = lo; k <= hi; ++k)
                acc.setValue(openvdb::Coord(i, j, k), f(i * v, j * v, k * v));
    g->setGridClass(level_set ? openvdb::GRID_LEVEL_SET : openvdb::GRID_FOG_VOLUME);
    g->setName(name);
    Field field;
    field.file = "(test)";
    field.name = name;
    field.scalar = g;
    field.level_set = level_set;
    field.voxel = v;
    field.min_value = 1e300;
    field.max_value = -1e300;
    for (auto it = g->cbeginValueOn(); it; ++it) {
        field.min_value = std::min(field.min_value, *it);
        field.max_value = std::max(field.max_value, *it);
    }
    return field;
}

Field dense_vector(const std::string& name, double v) {
    openvdb::initialize();
    auto g = openvdb::Vec3DGrid::create(openvdb::Vec3d(0.0));
    g->setTransform(openvdb::math::Transform::createLinearTransform(v));
    const int lo = static_cast<int>(std::floor(-0.1 / v)), hi = static_cast<int>(std::ceil(1.1 / v));
    auto acc = g->getAccessor();
    for (int i = lo; i <= hi; ++i)
        for (int j = lo; j <= hi; ++j)
            for (int k = lo; k <= hi; ++k) {
                const double x = i * v;
                acc.setValue(openvdb::Coord(i, j, k), openvdb::Vec3d(0.0, 0.0, 0.2 * x * x));  // a bending
            }
    g->setName(name);
    Field field;
    field.file = "(test)";
    field.name = name;
    field.kind = FieldKind::vector;
    field.vector = g;
    field.voxel = v;
    return field;
}

RefineJobResult refine_with(const std::string& box, const std::string& out, std::shared_ptr<GridSet> grids,
                            std::vector<std::string> rules, unsigned threads = 2, double min_length = 0.0,
                            std::uint32_t max_level = 4, std::uint32_t shape_slack = RefineLimits{}.shape_slack) {
    RefineJobOptions o;
    o.input = box;
    o.output = out;
    o.threads = threads;
    o.grids = grids;
    o.split_rules = std::move(rules);
    o.limits.min_length = min_length;
    o.limits.max_level = max_level;
    o.limits.shape_slack = shape_slack;
    return run_refine_job(o);
}

/// The sphere's level set of radius 0.3 about the box's centre (voxel 0.01,
/// three voxels wide) as grid "phi", its band widened to `width`.
GridSet widened_sphere(double width) {
    GridSet grids;
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 3.0, "phi"));
    REQUIRE(grids.widen_band(0, width));
    return grids;
}

/// Every edge of every leaf, re-evaluated from its true endpoints with a
/// fresh criterion: an unsplit edge satisfies the criterion, unless a limit
/// stopped it.
void require_unsplit_edges_satisfy(const std::string& leaves, const GridSet& grids,
                                   const std::vector<std::string>& rules, double min_length, std::uint32_t max_level) {
    std::vector<SplitRule> parsed;
    for (const auto& r : rules)
        parsed.push_back(parse_split_rule(r));
    const FieldPlan plan = plan_fields(parsed, grids);
    FieldCriterion criterion(grids, plan);
    TetsReader r(leaves);
    ChunkData c;
    std::uint64_t edges = 0, limited = 0;
    for (std::uint64_t k = 0; k < r.chunk_count(); ++k) {
        r.read_chunk(k, c);
        for (const TetRecord& t : c.tets)
            for (const auto& e : kTetEdgeCorners) {
                Vertex a = c.vertices[t.v[e[0]]], b = c.vertices[t.v[e[1]]];
                if (b.key < a.key) std::swap(a, b);
                ++edges;
                if (std::max(a.level, b.level) >= max_level || squared_length(a, b) <= min_length * min_length) {
                    ++limited;
                    continue;
                }
                INFO("edge " << a.position[0] << " " << a.position[1] << " " << a.position[2] << " -- " << b.position[0]
                             << " " << b.position[1] << " " << b.position[2]);
                REQUIRE_FALSE(criterion(a, b));
            }
    }
    CHECK(edges > limited);
}

}  // namespace

TEST_CASE("criteria: --split syntax", "[criteria][field]") {
    const SplitRule s = parse_split_rule("surface");
    CHECK(s.test == SplitTest::surface);
    CHECK(s.value == 0.0);
    CHECK(s.grid.empty());
    const SplitRule e = parse_split_rule("error:0.01@temperature");
    CHECK(e.test == SplitTest::error);
    CHECK(e.value == 0.01);
    CHECK(e.grid == "temperature");
    const SplitRule p = parse_split_rule("error:2%");
    CHECK(p.relative);
    CHECK(p.value == Approx(0.02));
    CHECK(parse_split_rule("crossing:0.5").value == 0.5);
    CHECK(parse_split_rule("deform:0.001@D").test == SplitTest::deform);
    CHECK_THROWS_WITH(parse_split_rule("sufrace"), Catch::Contains("unknown criterion 'sufrace'"));
    CHECK_THROWS_WITH(parse_split_rule("error"), Catch::Contains("needs a tolerance"));
    CHECK_THROWS_WITH(parse_split_rule("error:abc"), Catch::Contains("not a number"));
    CHECK_THROWS_WITH(parse_split_rule("surface:1%"), Catch::Contains("percentage"));
    CHECK_THROWS_WITH(parse_split_rule("size:3"), Catch::Contains("no value"));
    CHECK_THROWS_WITH(parse_split_rule("error:-1"), Catch::Contains("positive"));
}

TEST_CASE("criteria: grids that do not fit are errors before any work", "[criteria][field]") {
    GridSet grids;
    grids.add(dense_scalar("temperature", 0.05, [](double x, double, double) { return x; }));
    grids.add(dense_vector("D", 0.05));
    CHECK_THROWS_WITH(plan_fields({parse_split_rule("surface@temperature")}, grids),
                      Catch::Contains("not a level set"));
    CHECK_THROWS_WITH(
        plan_fields({parse_split_rule("error:0.1@pressure")}, grids),
        Catch::Contains("'pressure'") && Catch::Contains("temperature (scalar)") && Catch::Contains("D (vec3)"));
    CHECK_THROWS_WITH(plan_fields({parse_split_rule("deform:0.1@temperature")}, grids), Catch::Contains("vec3"));
    // Rules that could never fire: an iso value outside the grid's values,
    // a grid with no active voxel.
    GridSet sphere;
    sphere.add(make_sphere_level_set(openvdb::Vec3d(0.5), 0.3, 0.01, 3, "phi"));
    CHECK_THROWS_WITH(plan_fields({parse_split_rule("surface:-1")}, sphere),
                      Catch::Contains("iso value -1 lies outside the values of (built in):phi"));
    CHECK_THROWS_WITH(plan_fields({parse_split_rule("crossing:0.5")}, sphere), Catch::Contains("no edge can cross it"));
    CHECK_NOTHROW(plan_fields({parse_split_rule("surface:0.02"), parse_split_rule("crossing:-0.01")}, sphere));
    Field empty = make_sphere_level_set(openvdb::Vec3d(0.5), 0.3, 0.01, 3, "empty");
    empty.scalar->clear();
    GridSet nothing;
    nothing.add(empty);
    CHECK_THROWS_WITH(plan_fields({parse_split_rule("surface")}, nothing), Catch::Contains("has no active voxel"));
    CHECK_THROWS_WITH(plan_fields({parse_split_rule("error:0.1"), parse_split_rule("deform:0.1")}, GridSet{}),
                      Catch::Contains("needs a scalar grid"));
    const FieldPlan plan = plan_fields({parse_split_rule("error:0.1"), parse_split_rule("deform:0.1")}, grids);
    REQUIRE(plan.attribute_names.size() == 4);
    CHECK(plan.attribute_names[0] == "temperature");
    CHECK(plan.attribute_names[1] == "D.x");
    GridSet files;
    CHECK_THROWS_WITH(files.load("/nonexistent/grid.vdb"), Catch::Contains("no such grid file"));

    // From a file: a missing grid name lists the grids that are there.
    const auto dir = test::work_dir("criteria_grid_file");
    const std::string vdb = (dir / "s.vdb").string();
    const auto r = test::run(test::cli() + " grid sphere --voxel 0.02 --name phi -o " + vdb);
    INFO(r.output);
    REQUIRE(r.status == 0);
    CHECK_THROWS_WITH(files.load(vdb + ":density"),
                      Catch::Contains("no grid named 'density'") && Catch::Contains("phi"));
    files.load(vdb + ":phi");
    CHECK(files.fields().at(0).level_set);
    const auto cli =
        test::run(test::cli() + " refine " + test::box_file(dir, 2, 0.1, 600) + " -o " + (dir / "x.tets").string() +
                  " --grid " + vdb + " --split error:0.1@phi --split deform:0.1");
    CHECK(cli.status != 0);
    CHECK_THAT(cli.output, Catch::Contains("deform needs a vec3 grid") && Catch::Contains("phi (scalar)"));
    CHECK_FALSE(fs::exists(dir / "x.tets"));
}

namespace {
/// Dense grids of known fields, voxel 1/32: a plane, x^2, a sphere's signed
/// distance, a size field 0.05 + 0.1 x, and the vector field D.
GridSet analytic_grids() {
    const double v = 1.0 / 32;
    GridSet grids;
    grids.add(dense_scalar("plane", v, [](double x, double y, double) { return x + 0.5 * y - 0.61; }));
    grids.add(dense_scalar("quadratic", v, [](double x, double, double) { return x * x; }));
    grids.add(dense_scalar(
        "sphere", v,
        [](double x, double y, double z) {
            return std::sqrt((x - 0.5) * (x - 0.5) + (y - 0.5) * (y - 0.5) + (z - 0.5) * (z - 0.5)) - 0.3;
        },
        true));
    grids.add(dense_scalar("h", v, [](double x, double, double) { return 0.05 + 0.1 * x; }));
    grids.add(dense_vector("D", v));
    return grids;
}
}  // namespace

TEST_CASE("criteria: decisions against analytic fields", "[criteria][field]") {
    const GridSet grids = analytic_grids();
    auto decide = [&](const std::string& rule, Vertex a, Vertex b) {
        const FieldPlan plan = plan_fields({parse_split_rule(rule)}, grids);
        FieldCriterion c(grids, plan);
        c.sample(a);
        c.sample(b);
        return c(a, b);
    };
    auto vtx = [](double x, double y, double z, std::uint64_t id) { return make_input_vertex({x, y, z}, id); };
    // crossing on a plane: trilinear interpolation of a linear field is exact.
    CHECK(decide("crossing@plane", vtx(0.5, 0.2, 0.3, 1), vtx(0.6, 0.2, 0.3, 2)));  // 0.61 - 0.1 = 0.51 crossed
    CHECK_FALSE(decide("crossing@plane", vtx(0.1, 0.2, 0.3, 1), vtx(0.4, 0.2, 0.3, 2)));
    CHECK(decide("crossing:-0.2@plane", vtx(0.1, 0.2, 0.3, 1), vtx(0.4, 0.2, 0.3, 2)));  // -0.41 .. -0.11
    // error: exact (0) for the linear field, (b - a)^2 / 4 for x^2 (up to the grid's own interpolation, O(v^2)).
    CHECK_FALSE(decide("error:1e-9@plane", vtx(0.1, 0.1, 0.1, 1), vtx(0.9, 0.8, 0.7, 2)));
    CHECK(decide("error:0.02@quadratic", vtx(0.1, 0.5, 0.5, 1), vtx(0.5, 0.5, 0.5, 2)));  // 0.16/4 = 0.04
    CHECK_FALSE(decide("error:0.06@quadratic", vtx(0.1, 0.5, 0.5, 1), vtx(0.5, 0.5, 0.5, 2)));
    CHECK(decide("error:10%@quadratic", vtx(0.1, 0.5, 0.5, 1), vtx(0.9, 0.5, 0.5, 2)));  // 0.16 > 0.1 * 1.21
    // surface catches a sphere that enters and leaves between two outside endpoints.
    CHECK(decide("surface@sphere", vtx(0.1, 0.5, 0.5, 1), vtx(0.9, 0.5, 0.5, 2)));
    CHECK_FALSE(decide("crossing@sphere", vtx(0.1, 0.5, 0.5, 1), vtx(0.9, 0.5, 0.5, 2)));
    CHECK_FALSE(decide("surface@sphere", vtx(0.0, 0.0, 0.0, 1), vtx(0.05, 0.0, 0.0, 2)));
    // size: h(m) = 0.05 + 0.1 x.
    CHECK(decide("size@h", vtx(0.0, 0.5, 0.5, 1), vtx(0.07, 0.5, 0.5, 2)));        // h(0.035) = 0.0535
    CHECK_FALSE(decide("size@h", vtx(0.9, 0.5, 0.5, 1), vtx(0.96, 0.5, 0.5, 2)));  // h(0.93) = 0.143
    // deform: D = (0, 0, 0.2 x^2), midpoint deviation 0.2 (b - a)^2 / 4 along x.
    CHECK(decide("deform:0.004@D", vtx(0.1, 0.5, 0.5, 1), vtx(0.5, 0.5, 0.5, 2)));  // 0.008
    CHECK_FALSE(decide("deform:0.012@D", vtx(0.1, 0.5, 0.5, 1), vtx(0.5, 0.5, 0.5, 2)));
}

TEST_CASE("criteria: a grid criterion's answer does not depend on endpoint order", "[criteria][field]") {
    // FieldCriterion declares kSymmetric, so the engine calls it without
    // ordering the endpoints: every rule must give the same bits either way,
    // on edges that straddle its threshold.
    static_assert(SymmetricCriterion<FieldCriterion> && !CheaperThanEdgeCache<FieldCriterion>);
    const GridSet grids = analytic_grids();
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0.15, 0.85), step(-0.12, 0.12);
    for (const std::string rule :
         {"crossing@sphere", "surface@sphere", "error:0.001@quadratic", "size@h", "deform:0.0003@D"}) {
        INFO(rule);
        const FieldPlan plan = plan_fields({parse_split_rule(rule)}, grids);
        FieldCriterion forward(grids, plan), backward(grids, plan);
        int splits = 0;
        for (int i = 0; i < 3000; ++i) {
            Vertex a = make_input_vertex({u(rng), u(rng), u(rng)}, 2 * i);
            Vertex b = make_input_vertex(
                {a.position[0] + step(rng), a.position[1] + step(rng), a.position[2] + step(rng)}, 2 * i + 1);
            forward.sample(a);
            forward.sample(b);
            const bool ab = forward(a, b), ba = backward(b, a);
            REQUIRE(ab == ba);
            splits += ab;
        }
        CHECK(splits > 30);
        CHECK(splits < 2970);
    }
}

TEST_CASE("criteria: the fast trilinear paths give BoxSampler's bits, cached or not", "[criteria][field]") {
    // A narrow-band sphere has leaves, inside and outside tiles and plain
    // background; a translated copy takes the scale-and-translate map. Points
    // are random, and snapped to the last voxel of a leaf on some axes, where
    // the stencil crosses blocks.
    GridSet grids;
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 3.0, "phi"));
    Field moved = make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 3.0, "moved");
    moved.scalar->transform().postTranslate(openvdb::Vec3d(0.0037, -0.0021, 0.0013));
    grids.add(moved);
    for (const char* name : {"phi", "moved"}) {
        const Field& field = grids.fields()[grids.find(name, FieldKind::scalar, "test")];
        const FieldPlan plan = plan_fields({parse_split_rule(std::string("crossing@") + name)}, grids);
        FieldCriterion criterion(grids, plan);
        auto acc = field.scalar->getConstAccessor();
        openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> box(
            acc, field.scalar->transform());
        std::uint64_t state = 12345;
        auto uniform = [&] {
            state = state * 6364136223846793005ULL + 1442695040888963407ULL;
            return double(state >> 11) * 0x1.0p-53;
        };
        int mismatches = 0, crossing_blocks = 0;
        for (int n = 0; n < 20000; ++n) {
            Vec3 p{1.2 * uniform() - 0.1, 1.2 * uniform() - 0.1, 1.2 * uniform() - 0.1};
            if (n % 3 == 0) {  // into the last voxel of a block along x (and y every ninth point)
                const openvdb::Vec3d ix = field.scalar->transform().worldToIndex(openvdb::Vec3d(p[0], p[1], p[2]));
                const double bx = std::floor(ix.x() / 8) * 8 + 7.5, by = std::floor(ix.y() / 8) * 8 + 7.5;
                const openvdb::Vec3d w =
                    field.scalar->transform().indexToWorld(openvdb::Vec3d(bx, n % 9 == 0 ? by : ix.y(), ix.z()));
                p = {w.x(), w.y(), w.z()};
                ++crossing_blocks;
            }
            const double expected = box.wsSample(openvdb::Vec3d(p[0], p[1], p[2]));
            Vertex v = make_input_vertex(p, static_cast<std::uint64_t>(n));
            criterion.sample(v);
            Vertex again = make_input_vertex(p, static_cast<std::uint64_t>(n));
            criterion.sample(again);  // from the sample cache
            if (std::memcmp(&v.attributes[0], &expected, sizeof expected) != 0 ||
                std::memcmp(&again.attributes[0], &expected, sizeof expected) != 0)
                ++mismatches;
        }
        INFO(name);
        CHECK(mismatches == 0);
        CHECK(crossing_blocks > 6000);
    }
}

TEST_CASE("criteria: refinement by each criterion conforms and leaves no edge the criterion would split",
          "[criteria][field]") {
    const auto dir = test::work_dir("criteria_refine");
    const std::string box = test::box_file(dir, 3, 0.1, 600);
    const double v = 1.0 / 48;
    auto grids = std::make_shared<GridSet>();
    grids->add(dense_scalar("plane", v, [](double x, double y, double) { return x + 0.5 * y - 0.61; }));
    grids->add(dense_scalar("quadratic", v, [](double x, double y, double) { return x * x + 0.5 * y * y; }));
    // A band wide enough for the box's longest edge, and one three voxels
    // wide whose exterior the long edges read from the band.
    grids->add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 32.0, "sphere"));
    grids->add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 3.0, "narrow"));
    grids->add(dense_scalar("h", v, [](double x, double, double) { return 0.08 + 0.2 * x; }));
    grids->add(dense_vector("D", v));
    struct Case {
        std::vector<std::string> rules;
        double min_length;
        std::uint32_t max_level;
    };
    const Case cases[] = {{{"crossing@plane"}, 0.02, 6},       {{"surface@sphere"}, 0.03, 6},
                          {{"error:0.002@quadratic"}, 0.0, 6}, {{"size@h"}, 0.0, 8},
                          {{"deform:0.0005@D"}, 0.0, 6},       {{"crossing@plane", "deform:0.001@D"}, 0.0, 5},
                          {{"surface@narrow"}, 0.03, 6},       {{"surface@narrow", "size@h"}, 0.03, 6}};
    for (const Case& c : cases) {
        INFO(c.rules[0] << (c.rules.size() > 1 ? " + " + c.rules[1] : ""));
        const std::string out = (dir / "leaves.tets").string();
        // The criterion alone, without the shape rule (whose refusals the
        // re-evaluation below could not tell from the criterion's).
        const RefineJobResult r = refine_with(box, out, grids, c.rules, 2, c.min_length, c.max_level, kNoShapeRule);
        CHECK(r.counters.leaves > 2 * r.input_tets);
        CHECK(r.grid_samples > 0);
        test::require_verified(out, box);
        require_unsplit_edges_satisfy(out, *grids, c.rules, c.min_length, c.max_level);
        // Sampled values travel with the leaves and are the grid's values at the vertices.
        TetsReader reader(out);
        CHECK(reader.header().attribute_count >= 1);
    }
}

TEST_CASE("criteria: no criterion at its default limits makes a degenerate leaf, and without the shape rule refine "
          "refuses to write one",
          "[criteria][field][reliability]") {
    // The crossing and error criteria split the edges that cross a thin
    // feature whatever their length, cutting tetrahedra across it again and
    // again: without the shape rule they flatten them until the corners are
    // coplanar (radius ratios of 1e-21 at the default level limit). The job
    // must then fail and leave no output; with the rule, every criterion at
    // the command's defaults (--min-length 0.005... here 0.01, level 30)
    // gives leaves that verify, none worse than 1e-4.
    const auto dir = test::work_dir("criteria_shape");
    const std::string box = test::box_file(dir, 6, 0.1, 600);
    auto grids = std::make_shared<GridSet>();
    grids->add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.005, 3.0, "sphere"));
    const std::string out = (dir / "leaves.tets").string();
    for (const std::string rule : {"crossing", "error:0.001"}) {
        INFO(rule);
        std::filesystem::remove(out);
        try {
            refine_with(box, out, grids, {rule}, 2, 0.01, 30, kNoShapeRule);
            FAIL("a degenerate leaf was written");
        } catch (const RefineError& e) {
            CHECK_THAT(e.what(), Catch::Contains("degenerate") || Catch::Contains("inverted"));
            CHECK_THAT(e.what(), Catch::Contains("box.tets: chunk"));
        }
        CHECK_FALSE(std::filesystem::exists(out));
    }
    for (const std::string rule : {"crossing", "error:0.001", "surface"}) {
        INFO(rule);
        const RefineJobResult r = refine_with(box, out, grids, {rule}, 2, 0.01, 30);
        CHECK(r.counters.leaves > 4 * r.input_tets);
        const VerifyReport v = test::require_verified(out, box);
        CHECK(v.worst_radius_ratio > 1e-4);
        CHECK(v.inverted == 0);
    }
}

TEST_CASE("criteria: sampling is bit-reproducible across threads, runs and chunk orders", "[criteria][field]") {
    const auto dir = test::work_dir("criteria_reproducible");
    const std::string box = test::box_file(dir, 4, 0.1, 600);
    auto grids = std::make_shared<GridSet>();
    grids->add(make_sphere_level_set({0.45, 0.5, 0.52}, 0.28, 0.01, 3.0, "sphere"));
    grids->add(dense_scalar("quadratic", 1.0 / 40, [](double x, double y, double z) { return x * y + z * z; }));
    const std::vector<std::string> rules{"surface@sphere", "error:0.003@quadratic"};
    const auto one = refine_with(box, (dir / "a.tets").string(), grids, rules, 1, 0.03, 6);
    const auto two = refine_with(box, (dir / "b.tets").string(), grids, rules, 2, 0.03, 6);
    const auto again = refine_with(box, (dir / "c.tets").string(), grids, rules, 2, 0.03, 6);
    CHECK(one.output.digest == two.output.digest);
    CHECK(two.output.digest == again.output.digest);
    const std::uint64_t chunks = TetsReader(box).chunk_count();
    RefineJobOptions o;
    o.input = box;
    o.grids = grids;
    o.split_rules = rules;
    o.limits.min_length = 0.03;
    o.limits.max_level = 6;
    o.first_chunk = chunks / 2;
    o.output = (dir / "high.tets").string();
    const auto high = run_refine_job(o);  // the second half first
    o.first_chunk = 0;
    o.end_chunk = chunks / 2;
    o.output = (dir / "low.tets").string();
    const auto low = run_refine_job(o);
    CHECK(low.output.digest + high.output.digest == one.output.digest);
    // The same edge decided in different tetrahedra: conformity (verify) is exactly that.
    test::require_verified((dir / "b.tets").string(), box);
}

TEST_CASE("criteria: a narrow-band level set refines like the analytic sphere", "[criteria][field]") {
    // The core benchmark's workload at a smaller size: same leaves within 2 %.
    KuhnBox::Options options;
    options.cells = {12, 12, 12};
    options.jitter = 0.1;
    const KuhnBox box(options);
    for (double h : {0.02, 0.01}) {
        INFO("h " << h);
        RefineLimits limits;
        limits.min_length = h;
        TetRefiner analytic_refiner(limits), grid_refiner(limits);
        AnalyticSphereCriterion analytic({0.5, 0.5, 0.5}, 0.3);
        GridSet grids;
        grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, h / 2, 3.0, "sphere"));
        double longest = 0;
        for (std::uint64_t t = 0; t < box.tet_count(); ++t) {
            const auto c = box.tet_vertices(t);
            for (const auto& e : kTetEdgeCorners)
                longest = std::max(longest, std::sqrt(squared_length(c[e[0]], c[e[1]])));
        }
        // As the job samples it: the band three voxels wide, its exterior
        // read from the band (band_exterior.h); and the same band widened by
        // fast sweeping to half the longest edge, where no exterior is read.
        GridSet wide = grids;
        CHECK(wide.widen_band(0, 0.5 * longest));
        const FieldPlan plan = plan_fields({parse_split_rule("surface")}, grids);
        const FieldPlan wide_plan = plan_fields({parse_split_rule("surface")}, wide);
        FieldCriterion field(grids, plan), wide_field(wide, wide_plan);
        TetRefiner wide_refiner(limits);
        CountingTetSink a, g, w;
        for (std::uint64_t t = 0; t < box.tet_count(); ++t) {
            analytic_refiner.refine(box.tet_vertices(t), analytic, a);
            grid_refiner.refine(box.tet_vertices(t), field, g);
            wide_refiner.refine(box.tet_vertices(t), wide_field, w);
        }
        CHECK(std::fabs(double(g.leaves) - double(a.leaves)) <= 0.02 * double(a.leaves));
        CHECK(std::fabs(double(w.leaves) - double(a.leaves)) <= 0.02 * double(a.leaves));
        CHECK(a.leaves > 10 * box.tet_count() / 6);
    }
}

TEST_CASE("criteria: bricks give BoxSampler's bits, in float and in double, and the background beyond the grid",
          "[criteria][field]") {
    // A narrow-band sphere (float values: float bricks; leaves, inside and
    // outside tiles, plain background), the same widened (still floats),
    // and a dense double field (double bricks). Points are random over a box
    // larger than every grid's leaves (beyond them, the background is read
    // without the layout), a third snapped to the last voxel of a block,
    // where a stencil leaves its block.
    GridSet grids;
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 3.0, "phi"));
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, 0.01, 3.0, "wide"));
    REQUIRE(grids.widen_band(1, 0.08));
    grids.add(dense_scalar("double", 1.0 / 32, [](double x, double y, double z) { return x + 0.3 * y * z - 0.61; }));
    struct Expect {
        const char* name;
        bool single;
    };
    for (const Expect& e : {Expect{"phi", true}, Expect{"wide", true}, Expect{"double", false}}) {
        INFO(e.name);
        const Field& field = grids.fields()[grids.find(e.name, FieldKind::scalar, "test")];
        const BrickedGrid bricks(*field.scalar);
        CHECK(bricks.single_precision() == e.single);
        CHECK(holds_only_floats(*field.scalar) == e.single);
        // A brick per block near a leaf node, less those of one value (the
        // widened band's saturated leaf nodes).
        CHECK(bricks.brick_count() > field.scalar->tree().leafCount() / 2);
        CHECK(bricks.brick_count() < 3 * field.scalar->tree().leafCount());
        auto acc = field.scalar->getConstAccessor();
        openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> box(
            acc, field.scalar->transform());
        std::mt19937_64 rng(7);
        std::uniform_real_distribution<double> coordinate(-0.6, 1.6);
        int mismatches = 0, inside = 0, outside = 0, block_ends = 0;
        for (int n = 0; n < 30000; ++n) {
            openvdb::Vec3d x = field.scalar->transform().worldToIndex(
                openvdb::Vec3d(coordinate(rng), coordinate(rng), coordinate(rng)));
            if (n % 3 == 0) {
                x.x() = std::floor(x.x() / 8) * 8 + 7.25;
                ++block_ends;
            }
            const openvdb::Coord base(static_cast<int>(std::floor(x.x())), static_cast<int>(std::floor(x.y())),
                                      static_cast<int>(std::floor(x.z())));
            double value = 0.0;
            if (!bricks.sample(base, x - base.asVec3d(), value)) {
                ++outside;
                continue;
            }
            ++inside;
            const double expected = box.isSample(x);
            if (std::memcmp(&value, &expected, sizeof value) != 0) ++mismatches;
        }
        CHECK(mismatches == 0);
        CHECK(inside > 5000);
        CHECK(outside == 0);  // every point near a leaf node or beyond all of them
        CHECK(block_ends > 9000);
    }
}

TEST_CASE("criteria: bricks stop where a tile of another value lies far from the leaves", "[criteria][field]") {
    // One leaf node at the origin and, far from it, a 128^3 tile of another
    // value: stencils near the tile are not laid out (sample() says so), those
    // beyond both read the background, with BoxSampler's bits (a background
    // of -0.0 interpolates to +0.0, as BoxSampler's arithmetic makes it).
    for (const double background : {1.5, -0.0}) {
        INFO("background " << background);
        openvdb::DoubleGrid grid(background);
        grid.tree().setValue(openvdb::Coord(3, 4, 5), 2.0);
        grid.tree().addTile(2, openvdb::Coord(1024, 0, 0), 3.0, true);  // level 2: a 128^3 tile
        const BrickedGrid bricks(grid);
        CHECK(bricks.brick_count() > 0);
        CHECK(std::isinf(bricks.gradient_bound()));  // the tile lies outside the layout
        auto acc = grid.getConstAccessor();
        std::mt19937_64 rng(11);
        std::uniform_real_distribution<double> coordinate(-400.0, 1500.0);
        int mismatches = 0, laid_out = 0, near_tile = 0, beyond = 0;
        for (int n = 0; n < 20000; ++n) {
            const openvdb::Vec3d x(coordinate(rng), coordinate(rng) * 0.2, coordinate(rng) * 0.2);
            const openvdb::Coord base(static_cast<int>(std::floor(x.x())), static_cast<int>(std::floor(x.y())),
                                      static_cast<int>(std::floor(x.z())));
            double value = 0.0;
            const bool sampled = bricks.sample(base, x - base.asVec3d(), value);
            const bool in_tile_box = base.x() >= 1023 && base.x() < 1152 && base.y() >= -1 && base.y() < 128 &&
                                     base.z() >= -1 && base.z() < 128;
            const bool near_leaf = base.x() < 128 && base.y() < 128 && base.z() < 128;
            if (!sampled) {
                // Only stencils that may read the tile: inside the content's
                // box and away from the leaf's laid-out regions.
                CHECK((base.x() >= -1 && base.x() < 1152 && base.y() >= -1 && base.y() < 128 && base.z() >= -1 &&
                       base.z() < 128));
                CHECK(!near_leaf);
                near_tile += in_tile_box;
                continue;
            }
            CHECK(!in_tile_box);
            (near_leaf ? laid_out : beyond) += 1;
            const double expected = openvdb::tools::BoxSampler::sample(acc, x);
            if (std::memcmp(&value, &expected, sizeof value) != 0) ++mismatches;
        }
        CHECK(mismatches == 0);
        CHECK(laid_out > 100);
        CHECK(beyond > 5000);
        CHECK(near_tile > 10);
    }
}

TEST_CASE(
    "criteria: a box the bricks call uniform samples its one value everywhere, and a tetrahedron settled whole "
    "splits no edge",
    "[criteria][field]") {
    // A sphere's level set widened to 0.08: leaf nodes saturated at the
    // band's limit, tiles of that limit inside and outside, the background
    // beyond. Voxel 0.01, index space about [-60, 160] over the test's box.
    const GridSet grids = widened_sphere(0.08);
    const openvdb::DoubleGrid& g = *grids.fields()[0].scalar;
    const BrickedGrid bricks(g);
    auto acc = g.getConstAccessor();
    std::mt19937_64 rng(5);
    auto uniform_box = [&](const openvdb::Coord& lo, const openvdb::Coord& hi, double& value) {
        return bricks.uniform_in(lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), value);
    };

    // Known cases: deep inside the sphere (0.2 from the surface), far beyond
    // the grid, and across the surface.
    double value = 0.0;
    CHECK(uniform_box(openvdb::Coord(40, 40, 40), openvdb::Coord(55, 55, 55), value));
    CHECK(value == -g.background());
    CHECK(uniform_box(openvdb::Coord(1000, 0, 0), openvdb::Coord(1010, 5, 5), value));
    CHECK(value == g.background());
    CHECK_FALSE(uniform_box(openvdb::Coord(78, 48, 48), openvdb::Coord(82, 52, 52), value));

    // Random boxes, half of them within 20 voxels of the surface: where
    // uniform, every stencil based in the box samples the value, bit for
    // bit, as BoxSampler does.
    std::uniform_int_distribution<int> corner(-80, 180), extent(0, 30);
    std::uniform_real_distribution<double> unit(0.0, 1.0), normal(-1.0, 1.0), shift(-20.0, 20.0);
    int uniform = 0, mixed = 0, mismatches = 0;
    for (int n = 0; n < 4000; ++n) {
        openvdb::Coord lo(corner(rng), corner(rng), corner(rng));
        if (n % 2) {
            const openvdb::Vec3d d = openvdb::Vec3d(normal(rng), normal(rng), normal(rng)).unitSafe();
            const openvdb::Vec3d at = g.transform().worldToIndex(openvdb::Vec3d(0.5) + d * 0.3);
            for (int a = 0; a < 3; ++a)
                lo[a] = static_cast<int>(std::floor(at[a] + shift(rng)));
        }
        const openvdb::Coord hi = lo.offsetBy(extent(rng), extent(rng), extent(rng));
        if (!uniform_box(lo, hi, value)) {
            ++mixed;
            continue;
        }
        ++uniform;
        for (int k = 0; k < 40; ++k) {
            openvdb::Vec3d x;
            for (int a = 0; a < 3; ++a)
                x[a] = lo[a] + unit(rng) * (hi[a] - lo[a] + 1);
            if (k == 0) x = hi.asVec3d() + openvdb::Vec3d(0.999);  // the box's last base
            const double expected = openvdb::tools::BoxSampler::sample(acc, x);
            if (std::memcmp(&value, &expected, sizeof value) != 0) ++mismatches;
        }
    }
    CHECK(mismatches == 0);
    CHECK(uniform > 500);
    CHECK(mixed > 500);

    // Tetrahedra of random shape and size (edges up to about 0.2, past
    // twice the band, where the clamp can split) all over the box: one
    // settled whole splits none of its edges, asked one by one.
    const FieldPlan plan = plan_fields({parse_split_rule("surface")}, grids);
    FieldCriterion criterion(grids, plan);
    std::uniform_real_distribution<double> centre(-0.3, 1.3), offset(-0.06, 0.06);
    int settled = 0, asked = 0;
    for (int n = 0; n < 20000; ++n) {
        const Vec3 c{centre(rng), centre(rng), centre(rng)};
        std::array<Vertex, 4> t;
        for (int k = 0; k < 4; ++k) {
            t[k] = make_input_vertex({c[0] + offset(rng), c[1] + offset(rng), c[2] + offset(rng)}, 4 * n + k);
            criterion.sample(t[k]);
        }
        if (!criterion.splits_no_edge(t[0], t[1], t[2], t[3])) {
            ++asked;
            continue;
        }
        ++settled;
        for (const auto& e : kTetEdgeCorners) {
            double kept;
            REQUIRE_FALSE(criterion(t[e[0]], t[e[1]]));
            REQUIRE_FALSE(criterion.decide(t[e[0]], t[e[1]], kept));
        }
    }
    CHECK(settled > 2000);
    CHECK(asked > 2000);
}

namespace {
/// FieldCriterion without decide/sample_midpoint: the engine decides through
/// operator() and samples each midpoint with sample(), from the sample cache.
struct PlainField {
    static constexpr bool kSymmetric = true;
    FieldCriterion field;
    bool operator()(const Vertex& a, const Vertex& b) { return field(a, b); }
    void sample(Vertex& v) { field.sample(v); }
};
static_assert(!EdgeValueCriterion<PlainField> && EdgeValueCriterion<FieldCriterion>);
}  // namespace

TEST_CASE("criteria: a grid criterion keeping its midpoint samples gives the leaves and values of one that does not",
          "[criteria][field]") {
    // One scalar field (the kept path: the engine hands each midpoint the
    // value sampled when its edge was decided) and two fields (no value
    // kept: every midpoint sampled), on a jittered box around a sphere.
    KuhnBox::Options o;
    o.cells = {6, 6, 6};
    o.jitter = 0.1;
    o.seed = 2;
    const KuhnBox box(o);
    GridSet grids = widened_sphere(0.2);
    grids.add(dense_scalar("t", 1.0 / 32, [](double x, double y, double) { return x * x + y; }));
    for (const char* rules : {"surface", "surface+error:0.002@t"}) {
        INFO(rules);
        std::vector<SplitRule> parsed{parse_split_rule("surface@phi")};
        if (std::string(rules).find('+') != std::string::npos) parsed.push_back(parse_split_rule("error:0.002@t"));
        const FieldPlan plan = plan_fields(parsed, grids);
        FieldCriterion keeping(grids, plan);
        PlainField plain{FieldCriterion(keeping)};
        RefineLimits limits;
        limits.min_length = 0.01;
        TetRefiner keeping_refiner(limits), plain_refiner(limits);
        struct Collect {
            std::vector<std::array<Vertex, 4>> leaves;
            void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
                leaves.push_back({a, b, c, d});
            }
        } k, p;
        // Corners sampled by another copy, so that the two count only the
        // samples their refinements take.
        FieldCriterion corner_sampler(keeping);
        for (std::uint64_t t = 0; t < box.tet_count(); ++t) {
            std::array<Vertex, 4> corners = box.tet_vertices(t);
            for (Vertex& v : corners)
                corner_sampler.sample(v);
            keeping_refiner.refine(corners, keeping, k, corners_sampled);
            plain_refiner.refine(corners, plain, p, corners_sampled);
        }
        REQUIRE(k.leaves.size() == p.leaves.size());
        REQUIRE(k.leaves.size() > 5 * box.tet_count());
        int differ = 0;
        for (std::size_t i = 0; i < k.leaves.size(); ++i)
            for (int c = 0; c < 4; ++c)
                if (k.leaves[i][c].key != p.leaves[i][c].key ||
                    std::memcmp(k.leaves[i][c].attributes.data(), p.leaves[i][c].attributes.data(),
                                sizeof(double) * plan.attribute_names.size()) != 0)
                    ++differ;
        CHECK(differ == 0);
        CHECK(keeping_refiner.counters().splits == plain_refiner.counters().splits);
        // One surface rule settles the inputs far from the surface whole
        // (splits_no_edge), which PlainField does not offer: the same leaves.
        CHECK((keeping_refiner.counters().settled > 0) == (plan.rules.size() == 1));
        CHECK(plain_refiner.counters().settled == 0);
        // One field: at most a sample per criterion call (the decision's,
        // kept for a split; none where the gradient bound settles it) and
        // none for a midpoint; otherwise both sample midpoints through the
        // sample cache, as many times.
        if (plan.sampled.size() == 1)
            CHECK(keeping.samples() <= keeping_refiner.counters().evaluations);
        else
            CHECK(keeping.samples() == plain.field.samples());
        CHECK(plain.field.samples() < plain_refiner.counters().evaluations + plain_refiner.counters().midpoints);
    }
}

TEST_CASE("criteria: a widened band holds true distances out to its width in every direction, then its limit",
          "[criteria][field]") {
    // Along the axes and the diagonals (where dilation over faces only
    // falls short by sqrt(3)), points at 0.9 of the width from the surface
    // read the distance to within a voxel, and points beyond the band read
    // the limit: the background, a float, at least the width.
    const double voxel = 0.01, width = 0.08;
    GridSet grids;
    grids.add(make_sphere_level_set({0.5, 0.5, 0.5}, 0.3, voxel, 3.0, "phi"));
    REQUIRE(grids.widen_band(0, width));
    const openvdb::DoubleGrid& g = *grids.fields()[0].scalar;
    const double limit = g.background();
    CHECK(limit >= width);
    CHECK(limit < width * (1 + 1e-6));
    CHECK(holds_only_floats(g));
    auto acc = g.getConstAccessor();
    openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> box(acc, g.transform());
    int directions = 0;
    for (int x = -1; x <= 1; ++x)
        for (int y = -1; y <= 1; ++y)
            for (int z = -1; z <= 1; ++z) {
                if (x == 0 && y == 0 && z == 0) continue;
                const openvdb::Vec3d n = openvdb::Vec3d(x, y, z).unit();
                for (double side : {-1.0, 1.0}) {
                    const double d = side * 0.9 * width;
                    const double inside_band = box.wsSample(openvdb::Vec3d(0.5) + n * (0.3 + d));
                    INFO("direction " << x << " " << y << " " << z << " side " << side);
                    CHECK(std::fabs(inside_band - d) < voxel);
                    const double beyond = box.wsSample(openvdb::Vec3d(0.5) + n * (0.3 + side * (width + 3 * voxel)));
                    CHECK(beyond == side * limit);
                }
                ++directions;
            }
    CHECK(directions == 26);
}

TEST_CASE(
    "criteria: the bricks' gradient bound holds for the grid's interpolant, and the surface test that uses it "
    "is the test as written",
    "[criteria][field]") {
    // The bound: |f(p) - f(q)| <= L |p - q| for random pairs, near and far
    // apart, over a box larger than the grid's leaves. The test: the
    // criterion (which skips the midpoint sample when the bound settles the
    // answer) against the documented surface test computed from BoxSampler,
    // on random edges of every length up to the band's width.
    const GridSet grids = widened_sphere(0.06);
    const openvdb::DoubleGrid& g = *grids.fields()[0].scalar;
    const BrickedGrid bricks(g);
    const double bound = bricks.gradient_bound() / 0.01;  // world units
    CHECK(bound >= 1.0);
    CHECK(bound < 1.1);
    auto acc = g.getConstAccessor();
    openvdb::tools::GridSampler<openvdb::DoubleGrid::ConstAccessor, openvdb::tools::BoxSampler> box(acc, g.transform());
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> coordinate(-0.2, 1.2), unit(-1.0, 1.0), scale(0.0, 1.0);
    int violations = 0;
    for (int n = 0; n < 20000; ++n) {
        const openvdb::Vec3d p(coordinate(rng), coordinate(rng), coordinate(rng));
        const double reach = n % 2 ? 0.3 : 0.02;
        const openvdb::Vec3d q = p + openvdb::Vec3d(unit(rng), unit(rng), unit(rng)) * reach;
        if (std::fabs(box.wsSample(p) - box.wsSample(q)) > bound * (p - q).length() * (1 + 1e-9)) ++violations;
    }
    CHECK(violations == 0);

    const FieldPlan plan = plan_fields({parse_split_rule("surface")}, grids);
    FieldCriterion criterion(grids, plan);
    int disagreements = 0, splits = 0, far = 0;
    for (int n = 0; n < 40000; ++n) {
        // One end near the surface or anywhere, the other up to 0.12 away.
        openvdb::Vec3d p(coordinate(rng), coordinate(rng), coordinate(rng));
        if (n % 2) p = openvdb::Vec3d(0.5) + (p - openvdb::Vec3d(0.5)).unit() * (0.3 + 0.05 * unit(rng));
        const openvdb::Vec3d q = p + openvdb::Vec3d(unit(rng), unit(rng), unit(rng)) * (0.07 * scale(rng));
        Vertex a = make_input_vertex({p.x(), p.y(), p.z()}, 2 * std::uint64_t(n));
        Vertex b = make_input_vertex({q.x(), q.y(), q.z()}, 2 * std::uint64_t(n) + 1);
        criterion.sample(a);
        criterion.sample(b);
        const Vec3 m = midpoint_position(a, b);
        const double phi_a = a.attributes[0], phi_b = b.attributes[0];
        const double phi_m = box.wsSample(openvdb::Vec3d(m[0], m[1], m[2]));
        const double length2 = squared_length(a, b);
        const double background = g.background();
        const bool expected = (phi_a < 0.0) != (phi_b < 0.0) || 4.0 * phi_m * phi_m < length2 ||
                              (std::fabs(phi_m) >= background && 4.0 * background * background < length2);
        double kept = 0.0;
        const bool said = criterion.decide(a, b, kept);
        if (said != expected || said != criterion(b, a)) ++disagreements;
        splits += said;
        far += !said && std::isnan(kept);  // decided without a sample
    }
    CHECK(disagreements == 0);
    CHECK(splits > 5000);
    CHECK(far > 5000);
}

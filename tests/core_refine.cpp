// Tests of core/refine.h: the depth-first engine.
#include <algorithm>
#include <bit>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <set>

#include "mesh_check.h"
#include "tetstream/core/refine.h"
#include "tetstream/core/tet_templates.h"
#include "tetstream/criteria/analytic_sphere.h"

using namespace tetstream;

namespace {

std::array<Vertex, 4> regular_tet() {
    return {make_input_vertex({0, 0, 0}, 0), make_input_vertex({1, 1, 0}, 1), make_input_vertex({0, 1, 1}, 2),
            make_input_vertex({1, 0, 1}, 3)};
}

// Splits exactly the input edges in `mask`: both endpoints are input corners
// (level 0) and the edge is one of the chosen ones.
struct RootEdges {
    std::array<Vertex, 4> corners;
    unsigned mask;
    bool operator()(const Vertex& a, const Vertex& b) const {
        for (int e = 0; e < 6; ++e) {
            const Vertex& p = corners[kTetEdgeCorners[e][0]];
            const Vertex& q = corners[kTetEdgeCorners[e][1]];
            if ((a.key == p.key && b.key == q.key) || (a.key == q.key && b.key == p.key)) return mask >> e & 1u;
        }
        return false;
    }
};

struct CollectingSink {
    std::vector<std::array<Vertex, 4>> leaves;
    void operator()(const Vertex& a, const Vertex& b, const Vertex& c, const Vertex& d) {
        leaves.push_back({a, b, c, d});
    }
};

/// The same leaves in the same order: corner keys and positions, bit for bit.
void require_same_leaves(const std::vector<std::array<Vertex, 4>>& x, const std::vector<std::array<Vertex, 4>>& y) {
    REQUIRE(x.size() == y.size());
    for (std::size_t i = 0; i < x.size(); ++i)
        for (int k = 0; k < 4; ++k) {
            REQUIRE(x[i][k].key == y[i][k].key);
            REQUIRE(x[i][k].position == y[i][k].position);
        }
}

struct OrderCheckingCriterion {
    bool canonical = true;
    bool operator()(const Vertex& a, const Vertex& b) {
        canonical = canonical && a.key < b.key;
        return squared_length(a, b) > 0.3;
    }
};

// Lemma behind the depth bound: in every template, for every assignment of
// levels to the corners, each child's level sum exceeds the parent's.
bool level_sum_grows(const TetSplitTemplate& t, const std::array<unsigned, 4>& level) {
    std::array<unsigned, 10> l{};
    for (int i = 0; i < 4; ++i)
        l[i] = level[i];
    for (int e = 0; e < 6; ++e)
        l[4 + e] = std::max(level[kTetEdgeCorners[e][0]], level[kTetEdgeCorners[e][1]]) + 1;
    const unsigned parent = level[0] + level[1] + level[2] + level[3];
    for (int c = 0; c < t.child_count; ++c) {
        unsigned s = 0;
        for (int k = 0; k < 4; ++k)
            s += l[t.children[c][k]];
        if (s <= parent) return false;
    }
    return true;
}

}  // namespace

TEST_CASE("refine: each split pattern of an input tetrahedron gives its template", "[core][refine]") {
    const auto corners = regular_tet();
    for (unsigned mask = 0; mask < 64; ++mask) {
        RefineLimits limits;
        limits.edge_cache_bits = 0;
        TetRefiner refiner(limits);
        RootEdges criterion{corners, mask};
        CollectingSink sink;
        refiner.refine(corners, criterion, sink);
        // The child count of the template the edge order selected.
        std::set<std::size_t> counts;
        for (int slot = 0; slot < 16; ++slot)
            if (kTetTemplateIndex[mask][slot] >= 0)
                counts.insert(kTetTemplates[kTetTemplateIndex[mask][slot]].child_count);
        CHECK(counts.count(sink.leaves.size()) == 1);
        double volume = 0;
        for (const auto& l : sink.leaves) {
            const double v = signed_volume(l[0].position, l[1].position, l[2].position, l[3].position);
            REQUIRE(v > 0);
            volume += v;
            for (const auto& x : l)
                REQUIRE(x.level <= 1);
        }
        CHECK(volume == Approx(1.0 / 3.0).epsilon(1e-14));
        CHECK(refiner.counters().leaves == sink.leaves.size());
        CHECK(refiner.counters().splits == (mask ? 1u : 0u));
    }
}

TEST_CASE("refine: the criterion sees canonically ordered endpoints", "[core][refine]") {
    TetRefiner refiner;
    OrderCheckingCriterion criterion;
    CountingTetSink sink;
    refiner.refine(regular_tet(), criterion, sink);
    CHECK(sink.leaves > 8);
    CHECK(criterion.canonical);
}

// The matching behind the lemma: each child's midpoints can be paired with
// distinct corners of the parent that the child does not keep, each midpoint
// with an endpoint of its own edge. Then every midpoint (level max + 1)
// outranks the corner it replaces, for any levels whatever.
bool has_replacement_matching(const std::array<std::uint8_t, 4>& child) {
    std::vector<int> midpoints, removed;
    for (int p : child)
        if (p >= 4) midpoints.push_back(p - 4);
    for (int c = 0; c < 4; ++c)
        if (std::find(child.begin(), child.end(), c) == child.end()) removed.push_back(c);
    if (midpoints.size() != removed.size()) return false;
    std::sort(removed.begin(), removed.end());
    do {
        bool ok = true;
        for (std::size_t i = 0; i < midpoints.size(); ++i) {
            const auto& e = kTetEdgeCorners[midpoints[i]];
            ok = ok && (e[0] == removed[i] || e[1] == removed[i]);
        }
        if (ok) return true;
    } while (std::next_permutation(removed.begin(), removed.end()));
    return false;
}

TEST_CASE("refine: every child of every template has a larger level sum", "[core][refine]") {
    for (const TetSplitTemplate& t : kTetTemplates)
        for (int c = 0; c < t.child_count && t.child_count > 1; ++c)
            REQUIRE(has_replacement_matching(t.children[c]));
    for (const TetSplitTemplate& t : kTetTemplates)
        for (unsigned code = 0; code < 256 && t.child_count > 1; ++code) {  // template 0 is "no split"
            const std::array<unsigned, 4> level{code & 3u, code >> 2 & 3u, code >> 4 & 3u, code >> 6 & 3u};
            REQUIRE(level_sum_grows(t, level));
        }
}

TEST_CASE("refine: depth, stack and pool stay within the bound on adversarial criteria", "[core][refine]") {
    struct OneFace {  // split only edges on input face 0
        bool operator()(const Vertex& a, const Vertex& b) const { return (a.input_faces & b.input_faces & 1u) != 0; }
    };
    struct LongestOnly {  // roughly "split only the longest edge": a tight length threshold
        bool operator()(const Vertex& a, const Vertex& b) const { return squared_length(a, b) > 0.9 * 2.0 / (1 << 6); }
    };
    const std::array<Vertex, 4> needle{make_input_vertex({0, 0, 0}, 0), make_input_vertex({8, 0.1, 0}, 1),
                                       make_input_vertex({4, 1, 0.1}, 2), make_input_vertex({5, 0.2, 1}, 3)};
    for (std::uint32_t level = 1; level <= 5; ++level) {
        RefineLimits limits;
        limits.max_level = level;
        TetRefiner refiner(limits);
        REQUIRE(refiner.stack_capacity() == tet_stack_capacity(level));
        CountingTetSink sink;
        SplitAll all;
        OneFace face;
        LongestOnly longest;
        test::HashCriterion hash{level, 2};
        for (const auto& t : {regular_tet(), needle}) {
            refiner.refine(t, all, sink);
            refiner.refine(t, face, sink);
            refiner.refine(t, longest, sink);
            refiner.refine(t, hash, sink);
        }
        const RefineCounters& c = refiner.counters();
        INFO("max level " << level);
        CHECK(c.max_depth <= tet_depth_bound(level));
        CHECK(c.max_depth >= level);  // uniform refinement reaches the level
        CHECK(c.max_stack <= tet_stack_capacity(level));
        CHECK(c.max_pool <= tet_pool_capacity(level));
    }
    // Levels never exceed the maximum.
    RefineLimits limits;
    limits.max_level = 3;
    TetRefiner refiner(limits);
    CollectingSink sink;
    SplitAll all;
    refiner.refine(regular_tet(), all, sink);
    CHECK(sink.leaves.size() == 512);  // 8^3: uniform to level 3
    for (const auto& l : sink.leaves)
        for (const auto& v : l)
            REQUIRE(v.level <= 3);
}

namespace {
/// The analytic sphere without its kCheaperThanEdgeCache: a criterion whose
/// answers the engine caches.
struct CachedSphere {
    AnalyticSphereCriterion sphere;
    void sample(Vertex& v) const { sphere.sample(v); }
    bool operator()(const Vertex& a, const Vertex& b) const { return sphere(a, b); }
};
static_assert(!CheaperThanEdgeCache<CachedSphere> && CheaperThanEdgeCache<AnalyticSphereCriterion> &&
              CheaperThanEdgeCache<const AnalyticSphereCriterion>);

/// The analytic sphere without its decide_pair: cheaper than the cache and
/// symmetric, asked one open edge at a time.
struct SingleSphere {
    static constexpr bool kCheaperThanEdgeCache = true;
    static constexpr bool kSymmetric = true;
    AnalyticSphereCriterion sphere;
    void sample(Vertex& v) const { sphere.sample(v); }
    bool operator()(const Vertex& a, const Vertex& b) const { return sphere(a, b); }
};
static_assert(PairDecidingCriterion<AnalyticSphereCriterion> && !PairDecidingCriterion<SingleSphere> &&
              !PairDecidingCriterion<CachedSphere>);

/// The cached sphere keeping phi at each decided edge's midpoint (an
/// EdgeValueCriterion), NaN for every third edge; sample_midpoint counts
/// the values it is handed that are not the midpoint's own phi.
struct AuditedKeepingSphere {
    AnalyticSphereCriterion sphere;
    std::uint64_t decided = 0, kept_used = 0, sampled = 0, wrong = 0;
    void sample(Vertex& v) const { sphere.sample(v); }
    bool operator()(const Vertex& a, const Vertex& b) const { return sphere(a, b); }
    bool decide(const Vertex& a, const Vertex& b, double& kept) {
        kept = ++decided % 3 == 0 ? std::numeric_limits<double>::quiet_NaN() : sphere.phi(midpoint_position(a, b));
        return sphere(a, b);
    }
    void sample_midpoint(Vertex& m, double kept) {
        sphere.sample(m);
        if (std::isnan(kept)) {
            ++sampled;
            return;
        }
        ++kept_used;
        if (std::memcmp(&kept, &m.attributes[0], sizeof kept) != 0) ++wrong;
    }
};
static_assert(EdgeValueCriterion<AuditedKeepingSphere> && !EdgeValueCriterion<CachedSphere>);

/// A random edge near the sphere: one endpoint within 0.02 of its surface,
/// the other up to 0.04 from it on each axis, both sampled, with the input
/// ids 2 id and 2 id + 1. Such edges straddle both of the sphere's tests.
std::array<Vertex, 2> edge_near_sphere(std::mt19937_64& rng, const AnalyticSphereCriterion& sphere, std::uint64_t id) {
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    const Vec3& c = sphere.center();
    const Vec3 dir = {unit(rng), unit(rng), unit(rng)};
    const double r = sphere.radius() + 0.02 * unit(rng);
    const double n = std::sqrt(dot(dir, dir)) + 1e-300;
    std::array<Vertex, 2> e{
        make_input_vertex({c[0] + r * dir[0] / n, c[1] + r * dir[1] / n, c[2] + r * dir[2] / n}, 2 * id)};
    const double l = 0.04 * std::abs(unit(rng));
    e[1] = make_input_vertex(
        {e[0].position[0] + l * unit(rng), e[0].position[1] + l * unit(rng), e[0].position[2] + l * unit(rng)},
        2 * id + 1);
    sphere.sample(e[0]);
    sphere.sample(e[1]);
    return e;
}

struct RefinedLeaves {
    std::vector<std::array<Vertex, 4>> leaves;
    RefineCounters counters;
};

/// Every tetrahedron of `mesh` refined under `limits` with criterion x and,
/// by a second refiner, with criterion y.
template <class X, class Y>
std::pair<RefinedLeaves, RefinedLeaves> refine_with_both(const test::TetMesh& mesh, const RefineLimits& limits, X& x,
                                                         Y& y) {
    TetRefiner x_refiner(limits), y_refiner(limits);
    CollectingSink x_sink, y_sink;
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        x_refiner.refine(mesh.corners(t), x, x_sink);
        y_refiner.refine(mesh.corners(t), y, y_sink);
    }
    return {{x_sink.leaves, x_refiner.counters()}, {y_sink.leaves, y_refiner.counters()}};
}
}  // namespace

TEST_CASE("refine: the edge cache changes the work, never the result", "[core][refine]") {
    const test::TetMesh mesh = test::kuhn_mesh(4, 0.1, 3);
    CachedSphere sphere{AnalyticSphereCriterion({0.5, 0.5, 0.5}, 0.3)};
    std::vector<std::array<Vertex, 4>> with, without;
    RefineCounters cached, uncached;
    for (std::uint32_t bits : {0u, 10u}) {
        RefineLimits limits;
        limits.edge_cache_bits = bits;
        limits.min_length = 0.02;
        TetRefiner refiner(limits);
        CollectingSink sink;
        for (std::size_t t = 0; t < mesh.tets.size(); ++t)
            refiner.refine(mesh.corners(t), sphere, sink);
        (bits ? with : without) = sink.leaves;
        (bits ? cached : uncached) = refiner.counters();
    }
    require_same_leaves(with, without);
    CHECK(cached.evaluations + cached.cache_hits == uncached.evaluations);
    CHECK(cached.evaluations < uncached.evaluations);
}

TEST_CASE("refine: a criterion's kept value reaches the midpoint of its edge, cached or not", "[core][refine]") {
    // Values kept in this tetrahedron, found in the cache from an earlier
    // one, none (NaN), and none because the maximum length split the edge
    // unasked: each midpoint gets its own edge's value, and the leaves are
    // those of the same criterion keeping nothing.
    const test::TetMesh mesh = test::kuhn_mesh(4, 0.1, 3);
    for (double max_length : {std::numeric_limits<double>::infinity(), 0.15})
        for (std::uint32_t bits : {0u, 10u}) {
            AuditedKeepingSphere keeping{AnalyticSphereCriterion({0.5, 0.5, 0.5}, 0.3)};
            CachedSphere plain{keeping.sphere};
            RefineLimits limits;
            limits.min_length = 0.02;
            limits.max_length = max_length;
            limits.edge_cache_bits = bits;
            const auto [kept_run, plain_run] = refine_with_both(mesh, limits, keeping, plain);
            INFO("max_length " << max_length << ", cache bits " << bits);
            CHECK(keeping.wrong == 0);
            CHECK(keeping.kept_used > 1000);
            CHECK(keeping.sampled > 300);
            CHECK(keeping.kept_used + keeping.sampled == kept_run.counters.midpoints);
            CHECK(kept_run.counters.evaluations == plain_run.counters.evaluations);
            CHECK(kept_run.counters.splits == plain_run.counters.splits);
            require_same_leaves(kept_run.leaves, plain_run.leaves);
        }
}

TEST_CASE("refine: a criterion cheaper than the edge cache is asked every time", "[core][refine]") {
    const test::TetMesh mesh = test::kuhn_mesh(4, 0.1, 3);
    SingleSphere cheap{AnalyticSphereCriterion({0.5, 0.5, 0.5}, 0.3)};
    CachedSphere cached{cheap.sphere};
    RefineLimits limits;
    limits.edge_cache_bits = 10;
    limits.min_length = 0.02;
    const auto [cheap_run, cached_run] = refine_with_both(mesh, limits, cheap, cached);
    const RefineCounters& c = cheap_run.counters;
    const RefineCounters& k = cached_run.counters;
    CHECK(c.cache_hits == 0);
    CHECK(k.cache_hits > 0);
    CHECK(c.evaluations == k.evaluations + k.cache_hits);
    CHECK(c.decisions == k.decisions);
    require_same_leaves(cheap_run.leaves, cached_run.leaves);
}

TEST_CASE("refine: a criterion deciding in pairs is asked about every edge, and gives the same leaves",
          "[core][refine]") {
    // Every path of the pair pass: edges below the level limit (the length
    // rule in the same pass), at it (the level rule per edge), with and
    // without a maximum length, on a jittered box around a sphere, where
    // splits larger than bisections occur (checked: a bisection decides 4
    // new edges, an input 6).
    const test::TetMesh mesh = test::kuhn_mesh(4, 0.1, 3);
    const AnalyticSphereCriterion paired({0.5, 0.5, 0.5}, 0.3);
    const SingleSphere single{paired};
    struct Case {
        std::uint32_t max_level;
        double max_length;
    };
    for (const Case& c : {Case{30, std::numeric_limits<double>::infinity()}, Case{3, 0.2}, Case{2, 0.1}}) {
        RefineLimits limits;
        limits.min_length = 0.02;
        limits.max_level = c.max_level;
        limits.max_length = c.max_length;
        const auto [paired_run, single_run] = refine_with_both(mesh, limits, paired, single);
        const RefineCounters& p = paired_run.counters;
        const RefineCounters& q = single_run.counters;
        CHECK(p.evaluations == p.decisions);
        CHECK(q.evaluations < q.decisions);
        CHECK(p.decisions == q.decisions);
        CHECK(p.splits == q.splits);
        CHECK(p.decisions > 6 * p.inputs + 4 * p.splits);
        REQUIRE(paired_run.leaves.size() > 2 * mesh.tets.size());
        require_same_leaves(paired_run.leaves, single_run.leaves);
    }
}

TEST_CASE("refine: the sphere's pair decision is its single decisions, bit for bit", "[core][refine]") {
    // Edges near the surface and near the midpoint test's threshold, paired
    // at random and in both endpoint orders.
    const AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
    std::mt19937_64 rng(23);
    int splits = 0;
    for (std::uint64_t i = 0; i < 20000; ++i) {
        const auto x = edge_near_sphere(rng, sphere, 2 * i), y = edge_near_sphere(rng, sphere, 2 * i + 1);
        const unsigned single = unsigned(sphere(x[0], x[1])) | unsigned(sphere(y[0], y[1])) << 1;
        REQUIRE(sphere.decide_pair(x[0], x[1], y[0], y[1]) == single);
        REQUIRE(sphere.decide_pair(x[1], x[0], y[1], y[0]) == single);
        REQUIRE(sphere.decide_pair(y[0], y[1], x[0], x[1]) == ((single >> 1) | (single & 1u) << 1));
        splits += std::popcount(single);
    }
    CHECK(splits > 2000);
    CHECK(splits < 38000);
}

TEST_CASE("refine: a sampling criterion samples every vertex", "[core][refine]") {
    AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
    RefineLimits limits;
    limits.min_length = 0.05;
    TetRefiner refiner(limits);
    CollectingSink sink;
    const test::TetMesh mesh = test::kuhn_mesh(2, 0.0, 1);
    for (std::size_t t = 0; t < mesh.tets.size(); ++t)
        refiner.refine(mesh.corners(t), sphere, sink);
    REQUIRE(sink.leaves.size() > mesh.tets.size());
    for (const auto& l : sink.leaves)
        for (const auto& v : l)
            REQUIRE(v.attributes[0] == sphere.phi(v.position));
}

TEST_CASE("refine: length limits are edge rules around the criterion", "[core][refine]") {
    struct Never {
        bool operator()(const Vertex&, const Vertex&) const { return false; }
    };
    const test::TetMesh mesh = test::random_delaunay_mesh(60, 4);
    auto leaves_of = [&](RefineLimits limits, auto criterion) {
        TetRefiner refiner(limits);
        CollectingSink sink;
        for (std::size_t t = 0; t < mesh.tets.size(); ++t)
            refiner.refine(mesh.corners(t), criterion, sink);
        return std::make_pair(sink.leaves, refiner.counters());
    };
    auto same = [](const std::vector<std::array<Vertex, 4>>& x, const std::vector<std::array<Vertex, 4>>& y) {
        if (x.size() != y.size()) return false;
        for (std::size_t i = 0; i < x.size(); ++i)
            for (int k = 0; k < 4; ++k)
                if (!(x[i][k].key == y[i][k].key)) return false;
        return true;
    };
    const double h = 0.12;
    // The length rules against a length criterion, which the shape rule
    // would restrain and the rules are not: without it.
    RefineLimits plain;
    plain.shape_slack = kNoShapeRule;
    const auto reference = leaves_of(plain, SplitLongerThan(h));
    REQUIRE(reference.first.size() > 4 * mesh.tets.size());

    // min_length with "split everything" is the length criterion.
    RefineLimits with_min = plain;
    with_min.min_length = h;
    const auto by_min = leaves_of(with_min, SplitAll{});
    CHECK(same(by_min.first, reference.first));
    // The same tree, so the same decisions; but the rule screens the short
    // edges out before the cache and the criterion.
    CHECK(by_min.second.decisions == reference.second.decisions);
    CHECK(by_min.second.evaluations + by_min.second.cache_hits <
          reference.second.evaluations + reference.second.cache_hits);

    // max_length with "never split" is the length criterion too, and the
    // criterion is never asked about an edge the rule forces.
    RefineLimits with_max = plain;
    with_max.max_length = h;
    const auto by_max = leaves_of(with_max, Never{});
    CHECK(same(by_max.first, reference.first));
    for (const auto& l : by_max.first)
        for (int e = 0; e < 6; ++e)
            REQUIRE(squared_length(l[kTetEdgeCorners[e][0]], l[kTetEdgeCorners[e][1]]) <= h * h);

    // Both: edges in (h/2, h] are the criterion's; the hash decides them.
    RefineLimits both;
    both.min_length = h / 2;
    both.max_length = h;
    test::HashCriterion hash{9, 2};
    const auto by_both = leaves_of(both, hash);
    for (const auto& l : by_both.first)
        for (int e = 0; e < 6; ++e) {
            const Vertex& a = l[kTetEdgeCorners[e][0]];
            const Vertex& b = l[kTetEdgeCorners[e][1]];
            const double d2 = squared_length(a, b);
            REQUIRE(d2 <= h * h);  // nothing longer than max_length survives
            // The criterion's unless the shape rule refused it.
            if (d2 > h * h / 4 && !shape_rule_refuses(a, b, d2, twice_shape_slack(both.shape_slack)))
                REQUIRE_FALSE(hash(a.key < b.key ? a : b, a.key < b.key ? b : a));
        }
    CHECK(by_both.first.size() > reference.first.size() / 2);
}

TEST_CASE("refine: an input the criterion settles whole gets the edge rules alone, and the same leaves",
          "[core][refine]") {
    // The hash criterion, and the same with splits_no_edge answering yes
    // exactly when the hash splits none of the six edges (what a criterion
    // may claim). With a maximum length, a settled input still splits its
    // long edges.
    struct Settling {
        test::HashCriterion hash;
        std::uint64_t asked = 0;
        bool operator()(const Vertex& a, const Vertex& b) const { return hash(a, b); }
        bool splits_no_edge(const Vertex& c0, const Vertex& c1, const Vertex& c2, const Vertex& c3) {
            ++asked;
            return hash.splits_none(c0, c1, c2, c3);
        }
    };
    static_assert(TetrahedronSettlingCriterion<Settling> && !TetrahedronSettlingCriterion<test::HashCriterion>);
    const test::TetMesh mesh = test::random_delaunay_mesh(80, 6);
    for (const double max_length : {std::numeric_limits<double>::infinity(), 0.2}) {
        INFO("max_length " << max_length);
        RefineLimits limits;
        limits.max_length = max_length;
        limits.max_level = 4;
        TetRefiner plain_refiner(limits), settling_refiner(limits);
        test::HashCriterion hash{5, 3};
        Settling settling{hash};
        CollectingSink plain, settled;
        const RefineCounters& p = plain_refiner.counters();
        const RefineCounters& s = settling_refiner.counters();
        std::uint64_t settled_with_long_edges = 0;
        for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
            const auto corners = mesh.corners(t);
            plain_refiner.refine(corners, hash, plain);
            const std::uint64_t leaves_before = s.leaves, settled_before = s.settled;
            settling_refiner.refine(corners, settling, settled);
            if (s.settled == settled_before) continue;
            // Settled: a leaf, unless an edge is longer than the maximum.
            bool long_edge = false;
            for (const auto& e : kTetEdgeCorners)
                long_edge = long_edge || squared_length(corners[e[0]], corners[e[1]]) > max_length * max_length;
            settled_with_long_edges += long_edge;
            REQUIRE((s.leaves - leaves_before == 1) == !long_edge);
        }
        require_same_leaves(plain.leaves, settled.leaves);
        CHECK(settling.asked == mesh.tets.size());
        CHECK(p.settled == 0);
        CHECK(s.settled > mesh.tets.size() / 20);
        CHECK(s.settled < mesh.tets.size());
        CHECK(s.decisions == p.decisions);  // a settled edge is still decided, by the rules
        CHECK(s.evaluations + s.cache_hits < p.evaluations + p.cache_hits);
        CHECK((settled_with_long_edges > 0) == std::isfinite(max_length));
    }
}

TEST_CASE("refine: the two-lane rules answer as the scalar rules do, to the last bit", "[core][refine]") {
    // Random points, and limits set to the exact squared length of some edge
    // and to its neighbours one ulp away, where any change in the order of
    // operations would show. The shape rule is checked against its
    // definition (log2 of lengths), with endpoint sizes around each edge's
    // own length.
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    std::array<Vertex, 12> pool;
    for (std::size_t i = 0; i < pool.size(); ++i)
        pool[i] = make_input_vertex({u(rng), u(rng), u(rng)}, i);
    std::array<const Vertex*, 12> at;
    for (std::size_t i = 0; i < 12; ++i)
        at[i] = &pool[i];
    SplitAll all;
    RefineLimits limits;
    detail::EdgeDecisionCache cache(0);
    int checked = 0, refused = 0, forced_seen = 0;
    for (int round = 0; round < 2000; ++round) {
        std::array<std::array<std::uint8_t, 2>, kMaxNewEdges> edge{};
        const int n = 1 + static_cast<int>(rng() % kMaxNewEdges);
        for (int i = 0; i < n; ++i) {
            edge[i][0] = static_cast<std::uint8_t>(rng() % 12);
            do
                edge[i][1] = static_cast<std::uint8_t>(rng() % 12);
            while (edge[i][1] == edge[i][0]);
        }
        const double exact = squared_length(pool[edge[0][0]], pool[edge[0][1]]);
        for (Vertex& v : pool)
            v.size_exponent = rng() % 3 == 0 ? kInputSizeExponent
                                             : static_cast<std::int16_t>(std::ilogb(exact) + 1023 - 9 + rng() % 10);
        limits.shape_slack = static_cast<std::uint32_t>(rng() % 4);
        detail::EdgeDecider<SplitAll> decide(all, limits, cache);
        for (const double limit : {exact, std::nextafter(exact, 0.0), std::nextafter(exact, 1e300), 9.0}) {
            decide.min_length2 = limit;
            decide.max_length2 = rng() % 2 ? std::numeric_limits<double>::infinity() : 2.0 * limit;
            decide.has_max_length = !std::isinf(decide.max_length2);
            std::uint32_t open = 0, forced = 0, askable = 0;
            for (int i = 0; i < n; ++i) {
                const Vertex& a = pool[edge[i][0]];
                const Vertex& b = pool[edge[i][1]];
                const double l2 = squared_length(a, b);
                // floor(log2) of squared lengths, as std::ilogb gives them.
                const int size = std::min<int>(a.size_exponent, b.size_exponent);
                const bool shaped = size == kInputSizeExponent ||
                                    std::ilogb(l2) + 1023 <= size + 2 * int(limits.shape_slack);
                const bool is_open = l2 > limit, is_forced = is_open && l2 > decide.max_length2;
                open |= static_cast<std::uint32_t>(is_open) << i;
                forced |= static_cast<std::uint32_t>(is_forced) << i;
                askable |= static_cast<std::uint32_t>(is_open && !is_forced && shaped) << i;
                refused += is_open && !shaped;
            }
            const auto rules = decide.rule_masks(at.data(), edge, n, true);
            REQUIRE(rules.open == open);
            REQUIRE(rules.forced == forced);
            REQUIRE(rules.askable == askable);
            forced_seen += forced != 0;
            ++checked;
        }
    }
    CHECK(checked == 8000);
    CHECK(forced_seen > 1000);
    CHECK(refused > 1000);
}

TEST_CASE("refine: the sphere criterion is its documented test, in either endpoint order", "[core][refine]") {
    // It declares kSymmetric, so the engine calls it without ordering the
    // endpoints: swapped arguments must give the same bits. Edges near the
    // surface and near the midpoint test's threshold, where rounding could
    // tell the orders apart if anything in the criterion were asymmetric.
    static_assert(SymmetricCriterion<AnalyticSphereCriterion>);
    const AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
    std::mt19937_64 rng(11);
    int splits = 0;
    for (std::uint64_t i = 0; i < 20000; ++i) {
        const auto [a, b] = edge_near_sphere(rng, sphere, i);
        const bool ab = sphere(a, b), ba = sphere(b, a);
        REQUIRE(ab == ba);
        // The documented test, written out: the criterion's scaled form must
        // give its bits.
        const double d2 = squared_distance({0.5, 0.5, 0.5}, midpoint_position(a, b));
        const double r2 = 0.3 * 0.3;
        const double u = 4.0 * d2 + 4.0 * r2 - squared_length(a, b);
        const bool crossing = (a.attributes[0] < 0.0) != (b.attributes[0] < 0.0);
        REQUIRE(ab == (crossing || u < 0.0 || u * u < 64.0 * r2 * d2));
        // And away from the threshold, the definition with a square root.
        const double phi_m = sphere.phi(midpoint_position(a, b)), half_length = 0.5 * std::sqrt(squared_length(a, b));
        if (std::abs(std::abs(phi_m) - half_length) > 1e-12) REQUIRE(ab == (crossing || std::abs(phi_m) < half_length));
        splits += ab;
    }
    // Both answers occur: the sample straddles the threshold.
    CHECK(splits > 1000);
    CHECK(splits < 19000);
}

TEST_CASE("refine: the sphere criterion's radius must be positive", "[core][refine]") {
    CHECK_THROWS_AS(AnalyticSphereCriterion({0, 0, 0}, 0.0), SettingError);
    CHECK_THROWS_AS(AnalyticSphereCriterion({0, 0, 0}, -1.0), SettingError);
    CHECK_THROWS_AS(AnalyticSphereCriterion({0, 0, 0}, std::nan("")), SettingError);
}

TEST_CASE("refine: an indexed tetrahedron refines as its corner array does", "[core][refine]") {
    const test::TetMesh mesh = test::kuhn_mesh(3, 0.1, 5);
    AnalyticSphereCriterion sphere({0.5, 0.5, 0.5}, 0.3);
    RefineLimits limits;
    limits.min_length = 0.03;
    TetRefiner by_array(limits), by_index(limits);
    CollectingSink array_sink, index_sink;
    std::vector<Vertex> vertices;
    for (std::size_t i = 0; i < mesh.points.size(); ++i) {
        vertices.push_back(make_input_vertex(mesh.points[i], i));
        sphere.sample(vertices.back());
    }
    for (std::size_t t = 0; t < mesh.tets.size(); ++t) {
        const auto& c = mesh.tets[t];
        by_array.refine({vertices[c[0]], vertices[c[1]], vertices[c[2]], vertices[c[3]]}, sphere, array_sink,
                        corners_sampled);
        by_index.refine(vertices.data(), {c[0], c[1], c[2], c[3]}, sphere, index_sink, corners_sampled);
    }
    REQUIRE(array_sink.leaves.size() > 2 * mesh.tets.size());
    require_same_leaves(array_sink.leaves, index_sink.leaves);
}

TEST_CASE("refine: canonical_edge orders endpoints by key without a branch", "[core][refine]") {
    for (std::uint64_t i = 0; i < 200; ++i) {
        const Vertex a = make_input_vertex({0, 0, 0}, i), b = make_input_vertex({1, 0, 0}, i + 1000);
        const CanonicalEdge ab = canonical_edge(a, b), ba = canonical_edge(b, a);
        CHECK(ab.lo == ba.lo);
        CHECK(ab.hi == ba.hi);
        CHECK(ab.lo->key < ab.hi->key);
        CHECK((ab.lo == &a) == (a.key < b.key));
    }
}

TEST_CASE("refine: bad input and limits are clear errors", "[core][refine]") {
    auto t = regular_tet();
    std::swap(t[2], t[3]);
    TetRefiner refiner;
    SplitAll all;
    CountingTetSink sink;
    CHECK_THROWS_AS(refiner.refine(t, all, sink), RefineError);
    auto flat = regular_tet();
    flat[3].position = {0.5, 0.5, 0.0};
    CHECK_THROWS_WITH(refiner.refine(flat, all, sink), Catch::Contains("inverted or degenerate"));
    RefineLimits limits;
    limits.max_level = kLevelCeiling + 1;
    CHECK_THROWS_AS(TetRefiner(limits), RefineError);
    RefineLimits negative;
    negative.min_length = -1.0;
    CHECK_THROWS_WITH(TetRefiner(negative), Catch::Contains("min_length"));
    RefineLimits zero;
    zero.max_length = 0.0;
    CHECK_THROWS_WITH(TetRefiner(zero), Catch::Contains("max_length"));
    RefineLimits nan;
    nan.min_length = std::nan("");
    CHECK_THROWS_AS(TetRefiner(nan), RefineError);
    std::array<Vertex, 3> line{make_input_vertex({0, 0, 0}, 0), make_input_vertex({1, 0, 0}, 1),
                               make_input_vertex({2, 0, 0}, 2)};
    TriRefiner tri;
    struct Count {
        int n = 0;
        void operator()(const Vertex&, const Vertex&, const Vertex&) { ++n; }
    } count;
    CHECK_THROWS_AS(tri.refine(line, all, count), RefineError);
}

TEST_CASE("refine: triangles, uniform and bounded", "[core][refine]") {
    for (std::uint32_t level = 1; level <= 6; ++level) {
        RefineLimits limits;
        limits.max_level = level;
        TriRefiner refiner(limits);
        std::array<Vertex, 3> t{make_input_vertex({0, 0, 0}, 0), make_input_vertex({1, 0, 0}, 1),
                                make_input_vertex({0.2, 0.9, 0}, 2)};
        struct Area {
            double sum = 0;
            std::uint64_t n = 0;
            void operator()(const Vertex& a, const Vertex& b, const Vertex& c) {
                sum += (b.position[0] - a.position[0]) * (c.position[1] - a.position[1]) -
                       (b.position[1] - a.position[1]) * (c.position[0] - a.position[0]);
                ++n;
            }
        } area;
        SplitAll all;
        refiner.refine(t, all, area);
        CHECK(area.n == (std::uint64_t(1) << (2 * level)));
        CHECK(area.sum == Approx(0.9).epsilon(1e-13));
        CHECK(refiner.counters().max_depth <= tri_depth_bound(level));
        CHECK(refiner.counters().max_stack <= tri_stack_capacity(level));
    }
}

// tetstream selftest: the compiled templates against a fresh generator run.
#include "selftest.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>
#include <set>

#include "tetstream/core/configurations.h"
#include "tetstream/core/geometry.h"
#include "tetstream/core/tet_template_generator.h"
#include "tetstream/core/tet_templates.h"

namespace tetstream::cli {
namespace {

bool same_template(const TetSplitTemplate& a, const TetSplitTemplate& b) {
    return a.child_count == b.child_count && a.children == b.children && a.new_edge_count == b.new_edge_count &&
           a.new_edges == b.new_edges && a.child_edge == b.child_edge;
}

}  // namespace

int run_selftest() {
    int failures = 0;
    const GeneratedTetTemplates fresh = generate_tet_templates();
    bool table_matches = fresh.templates.size() == static_cast<std::size_t>(kTetTemplateCount);
    for (std::size_t i = 0; table_matches && i < fresh.templates.size(); ++i)
        table_matches = same_template(fresh.templates[i], kTetTemplates[i]);
    for (unsigned m = 0; m < 64; ++m)
        for (int s = 0; s < 16; ++s)
            table_matches = table_matches && fresh.index[m][s] == kTetTemplateIndex[m][s];
    std::printf("templates: %d compiled, generator agrees: %s\n", kTetTemplateCount, table_matches ? "yes" : "NO");
    failures += !table_matches;

    // Every template on the regular reference tetrahedron: positive children,
    // volumes adding up exactly (dyadic coordinates, exact in doubles).
    const std::array<Vec3, 4> corner{{{0, 0, 0}, {4, 4, 0}, {0, 4, 4}, {4, 0, 4}}};
    std::array<Vec3, 10> point{};
    for (int i = 0; i < 4; ++i)
        point[i] = corner[i];
    for (int e = 0; e < 6; ++e)
        point[4 + e] = scale(add(corner[kTetEdgeCorners[e][0]], corner[kTetEdgeCorners[e][1]]), 0.5);
    const double parent = orient3d(point[0], point[1], point[2], point[3]);
    int bad_templates = 0;
    for (const TetSplitTemplate& t : kTetTemplates) {
        double sum = 0.0;
        bool positive = true;
        for (int c = 0; c < t.child_count; ++c) {
            const auto& ch = t.children[c];
            const double v = orient3d(point[ch[0]], point[ch[1]], point[ch[2]], point[ch[3]]);
            positive = positive && v > 0.0;
            sum += v;
        }
        bad_templates += !(positive && sum == parent);
    }
    std::printf("templates with a non-positive child or wrong volume: %d\n", bad_templates);
    failures += bad_templates != 0;

    int unrealisable = 0, realisable = 0;
    for (unsigned m = 0; m < 64; ++m)
        for (int s = 0; s < (m == 63 ? 1 : 16); ++s) {
            unrealisable += kTetTemplateIndex[m][s] == kUnrealisable;
            realisable += kTetTemplateIndex[m][s] >= 0;
        }
    std::printf("(mask, face diagonals) cases: %d realisable, %d unrealisable (twisted prisms)\n", realisable,
                unrealisable);

    std::set<unsigned> s4, rotations;
    for (unsigned m = 0; m < 64; ++m) {
        unsigned best_all = 64, best_even = 64;
        std::array<int, 4> perm{0, 1, 2, 3};
        int parity = 0;  // tracked via inversion count
        do {
            parity = 0;
            for (int i = 0; i < 4; ++i)
                for (int j = i + 1; j < 4; ++j)
                    parity ^= perm[i] > perm[j];
            const unsigned q = permute_mask(m, perm);
            best_all = std::min(best_all, q);
            if (!parity) best_even = std::min(best_even, q);
        } while (std::next_permutation(perm.begin(), perm.end()));
        s4.insert(best_all);
        rotations.insert(best_even);
    }
    std::printf("configurations: %zu under S4, %zu under rotations\n", s4.size(), rotations.size());
    failures += s4.size() != 11 || rotations.size() != 12;
    std::printf("%s\n", failures ? "selftest: FAILED" : "selftest: OK");
    return failures ? 1 : 0;
}

}  // namespace tetstream::cli

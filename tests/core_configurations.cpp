// Tests of core/configurations.h: Theorem 1 of Ruprecht & Müller (1998).
#include <algorithm>
#include <catch2/catch.hpp>
#include <set>

#include "tetstream/core/configurations.h"

using namespace tetstream;

namespace {
int parity(const std::array<int, 4>& p) {
    int inv = 0;
    for (int i = 0; i < 4; ++i)
        for (int j = i + 1; j < 4; ++j)
            inv += p[i] > p[j];
    return inv & 1;
}

std::set<unsigned> orbit(unsigned mask, bool rotations_only) {
    std::set<unsigned> o;
    std::array<int, 4> p{0, 1, 2, 3};
    do {
        if (!rotations_only || parity(p) == 0) o.insert(permute_mask(mask, p));
    } while (std::next_permutation(p.begin(), p.end()));
    return o;
}
}  // namespace

TEST_CASE("configurations: 64 patterns form 11 orbits under S4 and 12 under rotations", "[core][configurations]") {
    std::set<std::set<unsigned>> all, rotations;
    for (unsigned m = 0; m < 64; ++m) {
        all.insert(orbit(m, false));
        rotations.insert(orbit(m, true));
    }
    CHECK(all.size() == 11);
    CHECK(rotations.size() == 12);
    std::size_t covered = 0;
    for (const auto& o : all)
        covered += o.size();
    CHECK(covered == 64);  // orbits partition the patterns
}

TEST_CASE("configurations: names are the orbits, and only 3c is chiral", "[core][configurations]") {
    std::set<std::string_view> names;
    for (unsigned m = 0; m < 64; ++m) {
        names.insert(configuration_name(m));
        for (unsigned q : orbit(m, false))
            REQUIRE(configuration_name(q) == configuration_name(m));
        const bool chiral = orbit(m, true).size() < orbit(m, false).size();
        CHECK(chiral == (configuration_name(m) == "3c"));
    }
    CHECK(names == std::set<std::string_view>{"0", "1", "2a", "2b", "3a", "3b", "3c", "4a", "4b", "5", "6"});
}

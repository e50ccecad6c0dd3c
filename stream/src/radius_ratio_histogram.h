// tetstream — the leaves' shape, as verify and smooth report it: the
// radius ratio of a leaf from the six-volume the caller has, and a
// histogram of ratios from which the worst and any percentile are read.
// Plain data; one histogram per thread or chunk, merged.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tetstream/core/geometry.h"

namespace tetstream::detail {

/// The radius ratio 3 r_in / r_circ of radius_ratio (geometry.h), from the
/// six-volume the caller has: 12 V6^2 / (S sqrt(P)), S the sum of the face
/// normals' lengths (twice the area), P Heron's product of the opposite
/// edges' length products. Nine square roots where radius_ratio takes
/// eleven and its own determinant, which on the cheapest refinements is a
/// fifth of verify's work; equal to it within roundings (only the histogram
/// reads it). P is taken as two factors under two roots, each the fourth
/// power of a length, so that no product leaves the doubles' range for any
/// coordinates kLargestCoordinate allows.
inline double leaf_radius_ratio(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, double six_volume) {
    six_volume = std::fabs(six_volume);
    if (six_volume == 0.0) return 0.0;
    const Vec3 u = sub(b, a), v = sub(c, a), w = sub(d, a), x = sub(c, b), y = sub(d, b), z = sub(d, c);
    const double normals = norm(cross(u, v)) + norm(cross(u, w)) + norm(cross(v, w)) + norm(cross(x, y));
    const double p = std::sqrt(dot(u, u) * dot(z, z));
    const double q = std::sqrt(dot(v, v) * dot(y, y));
    const double r = std::sqrt(dot(w, w) * dot(x, x));
    const double heron =
        std::sqrt(std::fmax(0.0, (p + q + r) * (p + q - r))) * std::sqrt(std::fmax(0.0, (p - q + r) * (-p + q + r)));
    return 12.0 * (six_volume / normals) * (six_volume / heron);
}

/// Radius ratios in bins of equal width in log scale, 1/128 of an octave
/// (0.8 %) apart, down to 1e-20: the worst exactly, percentiles to within a
/// bin. A bin is the top bits of the ratio's IEEE representation, which
/// orders positive doubles and spaces its exponent logarithmically: no
/// log() a leaf.
class RadiusRatioHistogram {
public:
    void add(double q) {
        worst_ = std::min(worst_, q);
        ++count_;
        // 1e-20, 0 and NaN (a flat leaf) go to the last bin; a ratio a
        // rounding above 1 to the first.
        std::size_t bin = kBins - 1;
        if (q > 1e-20) bin = q >= 1.0 ? 0 : std::min<std::size_t>(kBins - 1, (kOne - bits(q)) >> kShift);
        ++bins_[bin];
    }
    /// Empty again, its bins kept (a pipeline slot's: no allocation a chunk).
    void clear() {
        std::fill(bins_.begin(), bins_.end(), 0);
        worst_ = 1.0;
        count_ = 0;
    }
    /// Adds another histogram's leaves (a thread's, a chunk's).
    void merge(const RadiusRatioHistogram& other) {
        for (std::size_t b = 0; b < kBins; ++b)
            bins_[b] += other.bins_[b];
        worst_ = std::min(worst_, other.worst_);
        count_ += other.count_;
    }
    double worst() const { return count_ ? worst_ : 0.0; }
    template <class Sink>
    void write(Sink& out) const {
        out.put_all(bins_);
        out.put(worst_);
        out.put(count_);
    }
    template <class Source>
    void read(Source& in) {
        in.get_all(bins_);
        if (bins_.size() != kBins) in.fail();
        worst_ = in.template get<double>();
        count_ = in.template get<std::uint64_t>();
    }
    /// The ratio below which a fraction p of the leaves lie (upper edge of its bin).
    double percentile(double p) const {
        const auto want = static_cast<std::uint64_t>(std::ceil(p * double(count_)));
        std::uint64_t seen = 0;
        for (std::size_t b = kBins; b-- > 0;) {
            seen += bins_[b];
            if (seen >= std::max<std::uint64_t>(want, 1))
                return std::bit_cast<double>(kOne - (std::uint64_t(b) << kShift));
        }
        return 1.0;
    }
    std::uint64_t count() const { return count_; }

private:
    static std::uint64_t bits(double q) { return std::bit_cast<std::uint64_t>(q); }
    static constexpr std::uint64_t kOne = 0x3FF0000000000000ULL;  // 1.0
    static constexpr int kShift = 52 - 7;                         // 2^7 bins an octave
    static constexpr std::size_t kBins = 67 * 128;                // 2^-67 < 1e-20
    std::vector<std::uint64_t> bins_ = std::vector<std::uint64_t>(kBins, 0);
    double worst_ = 1.0;
    std::uint64_t count_ = 0;
};

}  // namespace tetstream::detail

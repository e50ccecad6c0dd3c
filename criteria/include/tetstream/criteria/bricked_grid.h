// tetstream — a scalar OpenVDB grid laid out for trilinear sampling.
//
// BoxSampler reads the eight voxels of a stencil through a ValueAccessor:
// a probe of the accessor's cached nodes (a walk down the tree when the
// point moved to another block), and, when the stencil crosses from one 8^3
// block into the next (a third of all stencils), one walk for each block.
// Refinement samples the grid at scattered midpoints, so those walks, not
// the arithmetic, are most of a sample's cost. BrickedGrid copies the grid
// once into bricks: every block whose stencils can see more than one value
// becomes a 9^3 brick (the block and the first voxels of its +x, +y, +z
// neighbours), so every stencil based in the block lies in its brick; a
// block whose stencils see one value (inside a tile, or a leaf node
// saturated at a widened band's limit) is that value. A sample is then a
// table lookup and eight loads.
//
// The bricks hold the grid's values unchanged, as float when every value is
// a float (a float grid converted to double, GridSet), else as double; a
// sample interpolates them exactly as BoxSampler does, so it has BoxSampler's
// bits (tested); two interpolations at a time in SSE2 lanes, each lane with
// BoxSampler's operations in its order. A stencil beyond the grid's content
// (every leaf node and every tile of another value) reads the background.
// Elsewhere where the layout does not reach (far from every leaf node, or a
// grid too sparse for the region table), sample() says so and the caller
// uses the accessor.
//
// Memory: one 9^3 brick per leaf node and per block beside one on its low
// side, less those of one value: 2.9 KB a brick as float (a float leaf node
// is 2 KB; about as many bricks as leaf nodes for a widened level set), plus
// 20 KB per 128^3 region near a leaf node or beside one on its low side.
//
// Thread safety: built once, then read-only; one BrickedGrid serves all
// threads.
#pragma once

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace tetstream {
namespace detail {

/// An array of trivial values, uninitialized (the caller writes every
/// element before reading it: zeroing first would touch every page twice),
/// in 2 MiB huge pages where the system
/// grants them (Linux: madvise): samples land anywhere in the bricks, and
/// with 4 KiB pages most would also miss the TLB.
template <class T>
class HugePageArray {
public:
    HugePageArray() = default;
    explicit HugePageArray(std::size_t n);
    ~HugePageArray();
    HugePageArray(const HugePageArray&) = delete;
    HugePageArray& operator=(const HugePageArray&) = delete;
    HugePageArray& operator=(HugePageArray&& o) noexcept {
        std::swap(data_, o.data_);
        std::swap(size_, o.size_);
        return *this;
    }
    T* data() { return data_; }
    const T* data() const { return data_; }
    T& operator[](std::size_t i) { return data_[i]; }
    const T& operator[](std::size_t i) const { return data_[i]; }
    std::size_t size() const { return size_; }

private:
    T* data_ = nullptr;
    std::size_t size_ = 0;
};

/// The eight values of a trilinear stencil at v, in BoxSampler's order,
/// from an array whose y rows are kRow values apart and x planes kPlane.
template <int kRow, int kPlane, class V>
inline void gather_stencil(const V* v, double (&data)[2][2][2]) {
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j)
            for (int k = 0; k < 2; ++k)
                data[i][j][k] = v[i * kPlane + j * kRow + k];
}

#if defined(__SSE2__)
/// BoxSampler::trilinearInterpolation of the stencil whose z pairs
/// (value[i][j][0], value[i][j][1]) are the lanes of row_ij, with weights
/// (u, v, w): the same seven interpolations a + (b - a) * t in the same
/// order, two at a time in SSE2 lanes. Each lane does one interpolation's
/// operations, so the result has BoxSampler's bits (tested).
[[gnu::always_inline]] inline double trilinear_rows(__m128d row00, __m128d row01, __m128d row10, __m128d row11,
                                                    double u, double v, double w) {
    const __m128d tw = _mm_set1_pd(w);
    const __m128d a0 = _mm_unpacklo_pd(row00, row01), b0 = _mm_unpackhi_pd(row00, row01);
    const __m128d a1 = _mm_unpacklo_pd(row10, row11), b1 = _mm_unpackhi_pd(row10, row11);
    const __m128d along_z0 = _mm_add_pd(a0, _mm_mul_pd(_mm_sub_pd(b0, a0), tw));  // x = 0: y = 0, 1
    const __m128d along_z1 = _mm_add_pd(a1, _mm_mul_pd(_mm_sub_pd(b1, a1), tw));  // x = 1: y = 0, 1
    const __m128d c = _mm_unpacklo_pd(along_z0, along_z1), d = _mm_unpackhi_pd(along_z0, along_z1);
    const __m128d along_y = _mm_add_pd(c, _mm_mul_pd(_mm_sub_pd(d, c), _mm_set1_pd(v)));  // x = 0, 1
    const double x0 = _mm_cvtsd_f64(along_y), x1 = _mm_cvtsd_f64(_mm_unpackhi_pd(along_y, along_y));
    return x0 + (x1 - x0) * u;
}

/// Two adjacent values as doubles, in the low and high lanes.
[[gnu::always_inline]] inline __m128d load_pair(const float* v) {
    return _mm_cvtps_pd(_mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(v))));
}
[[gnu::always_inline]] inline __m128d load_pair(const double* v) {
    return _mm_loadu_pd(v);
}
#endif

/// BoxSampler::trilinearInterpolation of the stencil at `values` in an array whose
/// y rows are kRow values apart and x planes kPlane, with weights (u, v, w).
template <int kRow, int kPlane, class V>
[[gnu::always_inline]] inline double trilinear(const V* values, double u, double v, double w) {
#if defined(__SSE2__)
    return trilinear_rows(load_pair(values), load_pair(values + kRow), load_pair(values + kPlane),
                          load_pair(values + kPlane + kRow), u, v, w);
#else
    double data[2][2][2];
    gather_stencil<kRow, kPlane>(values, data);
    return openvdb::tools::BoxSampler::trilinearInterpolation(data, openvdb::Vec3d(u, v, w));
#endif
}

/// The same for eight equal values c (the arithmetic included: a tile of
/// -0.0 gives BoxSampler's +0.0).
[[gnu::always_inline]] inline double trilinear_constant(double c, double u, double v, double w) {
#if defined(__SSE2__)
    const __m128d row = _mm_set1_pd(c);
    return trilinear_rows(row, row, row, row, u, v, w);
#else
    double data[2][2][2];
    for (auto& plane : data)
        for (auto& row : plane)
            row[0] = row[1] = c;
    return openvdb::tools::BoxSampler::trilinearInterpolation(data, openvdb::Vec3d(u, v, w));
#endif
}

}  // namespace detail

class BrickedGrid {
public:
    /// Lays out `grid` (its values, not its transform: callers pass index
    /// coordinates). In parallel (TBB); time linear in the number of leaf
    /// nodes and of regions laid out.
    explicit BrickedGrid(const openvdb::DoubleGrid& grid);

    /// The trilinear sample of the stencil based at voxel `base`, with
    /// weights `uvw` (BoxSampler's: the index-space point minus base), into
    /// `value`. False, and `value` untouched, where the layout does not reach
    /// (the background beyond the grid's content is read without it).
    bool sample(const openvdb::Coord& base, const openvdb::Vec3d& uvw, double& value) const {
        return sample(base.x(), base.y(), base.z(), uvw[0], uvw[1], uvw[2], value);
    }
    /// The same with the base voxel (x, y, z) and weights (u, v, w) as scalars.
    bool sample(int x, int y, int z, double u, double v, double w, double& value) const {
        std::size_t entry;
        if (!block_entry(x, y, z, entry)) return sample_beyond(x, y, z, u, v, w, value);
        const std::int32_t block = blocks_[entry];
        if (block >= 0) {
            const std::size_t at =
                std::size_t(block) * kBrickValues + std::size_t((x & 7) * 81 + (y & 7) * 9 + (z & 7));
            value = single_ ? detail::trilinear<9, 81>(floats_.data() + at, u, v, w)
                            : detail::trilinear<9, 81>(doubles_.data() + at, u, v, w);
        } else {
            value = detail::trilinear_constant(constants_[std::size_t(~block)], u, v, w);
        }
        return true;
    }

    /// True when sample() returns `value` for every stencil based in the
    /// index box [x0, x1] x [y0, y1] x [z0, z1] (inclusive), whatever the
    /// weights: every such stencil reads one finite value c, beyond the
    /// grid's content or in blocks of that one value, and then
    /// trilinear_constant(c, u, v, w) is c + 0 whatever (u, v, w) in [0, 1).
    /// False, and `value` untouched, where that is not known (conservative:
    /// a box of one value can still be answered false). One table lookup:
    /// each block of one value records the largest cube of blocks of its
    /// value that it starts (up to 255 blocks a side).
    bool uniform_in(int x0, int y0, int z0, int x1, int y1, int z1, double& value) const {
        if (x1 < content_lo_.x() || y1 < content_lo_.y() || z1 < content_lo_.z() || x0 > content_hi_.x() ||
            y0 > content_hi_.y() || z0 > content_hi_.z())
            return constant_sample(background_, value);
        std::size_t at;
        if (!block_entry(x0, y0, z0, at)) return false;
        const std::int32_t block = blocks_[at];
        const int reach = extents_[at];  // 0 for a brick
        if ((x1 >> 3) - (x0 >> 3) >= reach || (y1 >> 3) - (y0 >> 3) >= reach || (z1 >> 3) - (z0 >> 3) >= reach)
            return false;
        return constant_sample(constants_[std::size_t(~block)], value);
    }

    /// L, in value per voxel: |f(p) - f(q)| <= L |p - q| (index space) for
    /// the trilinear interpolant f of the whole grid, inside the layout and
    /// out; infinity where that is not known (a tile of another value than
    /// the background far from every leaf node). From the largest
    /// differences along each axis of every cell in a brick (cells elsewhere
    /// see one value).
    double gradient_bound() const { return gradient_bound_; }

    std::size_t brick_count() const { return brick_count_; }
    std::size_t region_count() const { return region_count_; }
    bool single_precision() const { return single_; }
    std::size_t memory_bytes() const;

private:
    static constexpr int kRegionLog2 = 7;  ///< a region: 16^3 blocks, 128^3 voxels
    static constexpr int kRegionBlocks = 16;
    static constexpr int kBlocksPerRegion = kRegionBlocks * kRegionBlocks * kRegionBlocks;
    static constexpr int kBrickValues = 9 * 9 * 9;

    /// sample() outside the layout: the background where the stencil reads
    /// nothing else (beyond every leaf node and every tile of another
    /// value), else false.
    bool sample_beyond(int x, int y, int z, double u, double v, double w, double& value) const {
        if (x >= content_lo_.x() && y >= content_lo_.y() && z >= content_lo_.z() && x <= content_hi_.x() &&
            y <= content_hi_.y() && z <= content_hi_.z())
            return false;
        value = detail::trilinear_constant(background_, u, v, w);
        return true;
    }

    /// The sample of eight values c, where c is finite.
    static bool constant_sample(double c, double& value) {
        if (!std::isfinite(c)) return false;
        value = detail::trilinear_constant(c, 0.0, 0.0, 0.0);
        return true;
    }

    /// Fills extents_ from blocks_ (the constructor's last step).
    void measure_extents();

    /// The index in blocks_ (and extents_) of the block holding voxel
    /// (x, y, z); false outside the layout.
    bool block_entry(int x, int y, int z, std::size_t& entry) const {
        std::size_t slot;
        if (!table_slot(openvdb::Coord(x >> kRegionLog2, y >> kRegionLog2, z >> kRegionLog2), slot)) return false;
        const std::int32_t region = regions_[slot];
        if (region < 0) return false;
        constexpr int kMask = kRegionBlocks - 1;
        const int bx = (x >> 3) & kMask, by = (y >> 3) & kMask, bz = (z >> 3) & kMask;
        entry = std::size_t(region) * kBlocksPerRegion + std::size_t((bx * kRegionBlocks + by) * kRegionBlocks + bz);
        return true;
    }

    /// The slot of region r (in region coordinates: voxel >> kRegionLog2)
    /// in the region table; false outside the table.
    bool table_slot(const openvdb::Coord& r, std::size_t& slot) const {
        const std::uint32_t x = static_cast<std::uint32_t>(r.x() - region_origin_.x());
        const std::uint32_t y = static_cast<std::uint32_t>(r.y() - region_origin_.y());
        const std::uint32_t z = static_cast<std::uint32_t>(r.z() - region_origin_.z());
        if (x >= region_dims_[0] || y >= region_dims_[1] || z >= region_dims_[2]) return false;
        slot = (std::size_t(x) * region_dims_[1] + y) * region_dims_[2] + z;
        return true;
    }

    /// The largest squared gradient bound of the 8^3 cells of a brick.
    template <class V>
    static double cell_gradient2(const V* brick);

    /// The stencil bases that can read a value other than the background:
    /// one voxel below the box of the leaf nodes and other tiles, to its top
    /// (empty for a grid of the background alone).
    openvdb::Coord content_lo_{std::numeric_limits<int>::max()};
    openvdb::Coord content_hi_{std::numeric_limits<int>::min()};
    double background_ = 0.0;
    openvdb::Coord region_origin_{0, 0, 0};
    std::uint32_t region_dims_[3] = {0, 0, 0};
    std::vector<std::int32_t> regions_;           ///< dense over the regions' box: region number, or -1
    detail::HugePageArray<std::int32_t> blocks_;  ///< per region, per block: brick number, or ~constant
    std::vector<double> constants_;
    /// Per block, as blocks_: for a block of one value, the side (in blocks,
    /// at most 255) of the largest cube of blocks of that value whose lowest
    /// block it is; 0 for a brick.
    std::vector<std::uint8_t> extents_;
    detail::HugePageArray<float> floats_;  ///< bricks, single_
    detail::HugePageArray<double> doubles_;
    double gradient_bound_ = std::numeric_limits<double>::infinity();
    std::size_t brick_count_ = 0, region_count_ = 0;
    bool single_ = false;
};

/// True iff every value of the grid (voxels, tiles, background) is a float.
bool holds_only_floats(const openvdb::DoubleGrid& grid);

}  // namespace tetstream

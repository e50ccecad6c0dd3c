// tetstream — distances beyond a narrow band, read from the band itself.
//
// A narrow-band level set knows the signed distance phi only inside its
// band (|phi| below the background b); beyond, it returns +-b. The surface
// test (field_criterion.h) asks whether the surface comes within r = |e|/2
// of an edge's midpoint m; for an edge longer than 2b whose midpoint reads
// the clamp, the band alone cannot say. Every voxel v of the band bounds the
// distance from above, because the surface passes within |phi_v| of v:
//     d(m) <= |m - x_v| + |phi_v|          (x_v the voxel's world position)
// and the voxels along the segment from m to its nearest surface point make
// the least of these bounds tight: the segment crosses the whole band, and
// a voxel within half a voxel diagonal of it adds only O(h^2 / d). So
//     reaches(m, r)  iff  some band voxel v has |m - x_v| + |phi_v| < r
// says "the surface comes within r of m" for a true signed distance, and
// never says so where the band's values exclude it. It is a function of m,
// r and the grid alone, computed the same way in every tetrahedron around
// an edge, so decisions stay edge-local (docs/algorithm.md).
//
// This replaces widening the band by fast sweeping before a job, which cost
// in proportion to the grid and the longest input edge (seconds to minutes,
// gigabytes, single pass per job): a query costs in proportion to the band
// voxels within r of m, and only the few long edges whose midpoints lie
// beyond the band ask one. Built in time and memory of the band's leaf nodes
// (about 80 bytes each, none a voxel), it reads the voxels from the grid.
//
// Only active voxels whose |phi| is below the background count: an inactive
// or clamped value says "at least b", which bounds nothing from above.
// Active tiles count as boxes of one value (d <= dist(m, tile) + |phi|).
//
// Queries take a box, [lo, hi] (a point is lo == hi): reaches(box, r) iff
// some voxel has dist(box, x_v) + |phi_v| < r. In floating point, a box
// that contains m and a radius at least r give an answer at least as
// positive as the point's (the distance terms are monotone in each
// coordinate, pruning compares the same terms), so a tetrahedron-wide
// "no" implies "no" for every edge midpoint inside it (tested).
//
// Thread safety: built once, then read-only; one BandExterior serves all
// threads. The grid must outlive it and must not change.
#pragma once

#include <openvdb/openvdb.h>

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace tetstream {

class BandExterior {
public:
    using Box = std::array<double, 6>;  ///< lo x, y, z, hi x, y, z (world)

    /// Indexes the active leaf nodes and tiles of `grid` whose values lie
    /// below its background. An empty exterior (no such voxel) reaches nothing.
    explicit BandExterior(const openvdb::DoubleGrid& grid);

    /// True iff some band voxel v has dist(box, x_v) + |phi_v| < r.
    bool reaches(const Box& box, double r) const;
    bool reaches(const double (&point)[3], double r) const {
        return reaches(Box{point[0], point[1], point[2], point[0], point[1], point[2]}, r);
    }

    std::size_t block_count() const { return blocks_.size() + large_.size(); }

private:
    /// A leaf node (or an active tile) and the least |phi| of its voxels,
    /// over the whole node and over each of its 2^3 sub-blocks (rounded
    /// down to float; infinity where a sub-block has no band voxel).
    struct Block {
        Box world;  ///< contains every voxel's computed world position (widened a little)
        double least = 0.0;
        const openvdb::DoubleTree::LeafNodeType* leaf = nullptr;  ///< null: a tile of value `least`
        std::uint32_t sub_least = 0;  ///< leaf: index in sub_least_ of its 64 sub-blocks' floats, then 8 octants'
        openvdb::Coord tile_origin{0, 0, 0};                      ///< a tile's first voxel
    };
    /// 16^3 voxels (2^3 leaf nodes): the blocks within, contiguous in blocks_.
    struct Cell {
        Box world;
        double least = 0.0;
        std::uint32_t first = 0, count = 0;
    };
    struct CellKey {
        std::int32_t x, y, z;
        bool operator==(const CellKey&) const = default;
    };
    struct CellHash {
        std::size_t operator()(const CellKey& k) const {
            return std::size_t((std::uint64_t(std::uint32_t(k.x)) * 0x9e3779b97f4a7c15ULL) ^
                               (std::uint64_t(std::uint32_t(k.y)) * 0xc2b2ae3d27d4eb4fULL) ^
                               (std::uint64_t(std::uint32_t(k.z)) * 0x165667b19e3779f9ULL));
        }
    };
    static constexpr int kCellLog2 = 4;

    bool block_reaches(const Block& b, const Box& box, double r) const;
    bool voxels_reach(const openvdb::DoubleTree::LeafNodeType& leaf, int sub, const Box& box, double r) const;
    Box world_box(const openvdb::CoordBBox& index) const;
    void index_leaves();
    void index_tiles();
    void group_into_cells();
    void index_cells(const std::vector<CellKey>& keys);
    /// The index-space box of `box` widened by r.
    void index_range(const Box& box, double r, double (&lo)[3], double (&hi)[3]) const;
    Box sub_block_box(const openvdb::Coord& lo) const;  ///< the 2^3 voxels from lo
    /// A voxel's world position: t + s i for a uniform scale (and
    /// translation), else the transform's.
    openvdb::Vec3d position(const openvdb::Coord& ijk) const {
        if (!uniform_) return grid_->indexToWorld(ijk);
        return {translation_[0] + scale_ * ijk.x(), translation_[1] + scale_ * ijk.y(),
                translation_[2] + scale_ * ijk.z()};
    }

    const openvdb::DoubleGrid* grid_;
    double background_;
    bool uniform_ = false;
    double scale_ = 1.0;
    openvdb::Vec3d translation_{0.0, 0.0, 0.0};
    std::vector<float> sub_least_;  ///< 64 + 8 a leaf block: sub-blocks (2^3 voxels), then octants (4^3)
    /// The octant (4 (i >> 1) + 2 (j >> 1) + (k >> 1)) of sub-block 16 i + 4 j + k.
    static int octant_of_sub(int sub) { return (sub >> 5 & 1) << 2 | (sub >> 3 & 1) << 1 | (sub >> 1 & 1); }
    std::vector<Block> blocks_;  ///< grouped by cell
    std::vector<Block> large_;   ///< tiles larger than a cell
    std::vector<Cell> cells_;
    /// Cell lookup: a dense table of indices (-1: none) over the cells' box
    /// when it is small, else a hash map.
    std::vector<std::int32_t> dense_;
    std::int32_t dense_origin_[3] = {0, 0, 0}, dense_size_[3] = {0, 0, 0};
    std::unordered_map<CellKey, std::uint32_t, CellHash> sparse_;
    /// With the dense table: 8^3 cells at a time, their union's box and
    /// least value (infinity: none), so a query far from the band skips them.
    struct Super {
        Box world;
        double least;
    };
    std::vector<Super> supers_;
    std::int32_t super_size_[3] = {0, 0, 0};
    const Cell* find_cell(const CellKey& k) const {
        if (dense_.empty()) {
            const auto it = sparse_.find(k);
            return it == sparse_.end() ? nullptr : &cells_[it->second];
        }
        const std::int64_t x = std::int64_t(k.x) - dense_origin_[0], y = std::int64_t(k.y) - dense_origin_[1],
                           z = std::int64_t(k.z) - dense_origin_[2];
        if (x < 0 || y < 0 || z < 0 || x >= dense_size_[0] || y >= dense_size_[1] || z >= dense_size_[2])
            return nullptr;
        const std::int32_t i = dense_[std::size_t((x * dense_size_[1] + y) * dense_size_[2] + z)];
        return i < 0 ? nullptr : &cells_[std::size_t(i)];
    }
};

}  // namespace tetstream

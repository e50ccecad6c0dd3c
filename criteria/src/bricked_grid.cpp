// tetstream — laying out a scalar grid in bricks; see bricked_grid.h.
#include "tetstream/criteria/bricked_grid.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <sys/mman.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <new>
#include <type_traits>

namespace tetstream {
namespace {

/// The largest dense region table laid out (4 bytes an entry): 2^24 regions
/// span a box of 2^45 voxels. A sparser grid is sampled through its accessor.
constexpr std::size_t kMaxRegionTable = std::size_t(1) << 24;

std::uint64_t bits_of(double v) {
    std::uint64_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
}

bool is_float(double v) {
    return bits_of(static_cast<double>(static_cast<float>(v))) == bits_of(v);
}

/// Calls visit(box) for the box of every tile (not voxel) whose value is not
/// the background's, until visit returns false.
template <class Visit>
void visit_foreground_tiles(const openvdb::DoubleTree& tree, Visit&& visit) {
    const std::uint64_t background = bits_of(tree.background());
    auto tile = tree.cbeginValueAll();
    tile.setMaxDepth(openvdb::DoubleTree::ValueAllCIter::LEAF_DEPTH - 1);  // tiles only
    for (; tile; ++tile) {
        if (bits_of(*tile) == background) continue;
        openvdb::CoordBBox box;
        tile.getBoundingBox(box);
        if (!visit(box)) return;
    }
}

/// What a brick reads: the 2 x 2 x 2 blocks from its own to its +x, +y, +z
/// neighbours (index d = 4 dx + 2 dy + dz), each a leaf node's buffer or,
/// where there is none, the one value of its tile or the background.
struct BrickSources {
    const double* leaf[8];
    double value[8];
};

BrickSources brick_sources(openvdb::DoubleGrid::ConstAccessor& accessor, const openvdb::Coord& block) {
    BrickSources s;
    for (int d = 0; d < 8; ++d) {
        const openvdb::Coord o((block.x() + (d >> 2 & 1)) * 8, (block.y() + (d >> 1 & 1)) * 8,
                               (block.z() + (d & 1)) * 8);
        const auto* leaf = accessor.probeConstLeaf(o);
        s.leaf[d] = leaf ? leaf->buffer().data() : nullptr;
        s.value[d] = leaf ? 0.0 : accessor.getValue(o);
    }
    return s;
}

/// The 9^3 values of a brick (x major, as BrickedGrid lays them out) from
/// its sources: voxel (i, j, k) of the brick is voxel (i & 7, j & 7, k & 7)
/// of source 4 (i >> 3) + 2 (j >> 3) + (k >> 3); a leaf buffer is x major
/// too (offset 64 x + 8 y + z).
template <class V>
void fill_brick(const BrickSources& s, V* out) {
    for (int i = 0; i < 9; ++i)
        for (int j = 0; j < 9; ++j) {
            const int low = (i >> 3) * 4 + (j >> 3) * 2, high = low + 1;
            const int offset = (i & 7) * 64 + (j & 7) * 8;
            V* row = out + i * 81 + j * 9;
            if (s.leaf[low])
                for (int k = 0; k < 8; ++k)
                    row[k] = static_cast<V>(s.leaf[low][offset + k]);
            else
                for (int k = 0; k < 8; ++k)
                    row[k] = static_cast<V>(s.value[low]);
            row[8] = static_cast<V>(s.leaf[high] ? s.leaf[high][offset] : s.value[high]);
        }
}

/// True when the brick's own block is a leaf node of two values or more:
/// then the brick is not of one value, found in a few comparisons for most.
bool own_leaf_varies(const BrickSources& s) {
    if (!s.leaf[0]) return false;
    const std::uint64_t first = bits_of(s.leaf[0][0]);
    for (int i = 1; i < 512; ++i)
        if (bits_of(s.leaf[0][i]) != first) return true;
    return false;
}

/// True iff the brick's values are all one (bit for bit).
bool one_value_in(const double* brick) {
    const std::uint64_t first = bits_of(brick[0]);
    for (int i = 1; i < 729; ++i)
        if (bits_of(brick[i]) != first) return false;
    return true;
}

}  // namespace

namespace detail {

template <class T>
HugePageArray<T>::HugePageArray(std::size_t n) : size_(n) {
    if (n == 0) return;
    constexpr std::size_t kHuge = std::size_t(2) << 20;
    const std::size_t bytes = (n * sizeof(T) + kHuge - 1) / kHuge * kHuge;
    data_ = static_cast<T*>(std::aligned_alloc(kHuge, bytes));
    if (!data_) throw std::bad_alloc();
#if defined(__linux__)
    madvise(data_, bytes, MADV_HUGEPAGE);  // a hint: without it, plain pages
#endif
}

template <class T>
HugePageArray<T>::~HugePageArray() {
    std::free(data_);
}

template class HugePageArray<float>;
template class HugePageArray<double>;
template class HugePageArray<std::int32_t>;

}  // namespace detail

bool holds_only_floats(const openvdb::DoubleGrid& grid) {
    if (!is_float(grid.background())) return false;
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        const double* v = leaf->buffer().data();
        for (openvdb::Index i = 0; i < leaf->size(); ++i)
            if (!is_float(v[i])) return false;
    }
    auto tile = grid.tree().cbeginValueAll();
    tile.setMaxDepth(openvdb::DoubleTree::ValueAllCIter::LEAF_DEPTH - 1);  // tiles only
    for (; tile; ++tile)
        if (!is_float(*tile)) return false;
    return true;
}

BrickedGrid::BrickedGrid(const openvdb::DoubleGrid& grid) {
    const openvdb::DoubleTree& tree = grid.tree();
    // Blocks (8^3 voxels, a leaf node's) by their coordinates: voxel >> 3;
    // and the content's box: the leaf nodes and the tiles of another value
    // than the background.
    std::vector<openvdb::Coord> leaf_blocks;
    leaf_blocks.reserve(tree.leafCount());
    openvdb::CoordBBox content;
    for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf) {
        const openvdb::Coord o = leaf->origin();
        leaf_blocks.emplace_back(o.x() >> 3, o.y() >> 3, o.z() >> 3);
        content.expand(leaf->getNodeBoundingBox());
    }
    visit_foreground_tiles(tree, [&](const openvdb::CoordBBox& box) {
        content.expand(box);
        return true;
    });
    background_ = grid.background();
    if (!content.empty()) {
        content_lo_ = content.min() - openvdb::Coord(1, 1, 1);
        content_hi_ = content.max();
    }
    if (leaf_blocks.empty()) return;  // tiles only: the accessor is as fast
    // A stencil based in block b reads blocks b .. b + 1, so the blocks that
    // can see a leaf node are those of the leaf nodes and their low sides.
    openvdb::Coord lo = leaf_blocks[0], hi = leaf_blocks[0];
    for (const openvdb::Coord& b : leaf_blocks) {
        lo.minComponent(b);
        hi.maxComponent(b);
    }
    lo -= openvdb::Coord(1, 1, 1);
    constexpr int kBlockLog2 = kRegionLog2 - 3;
    // One more region on the low side: the regions beside those with leaf
    // nodes are laid out too (below: the gradient bound covers them).
    region_origin_ = openvdb::Coord((lo.x() >> kBlockLog2) - 1, (lo.y() >> kBlockLog2) - 1, (lo.z() >> kBlockLog2) - 1);
    std::size_t table = 1;
    for (int a = 0; a < 3; ++a) {
        region_dims_[a] = static_cast<std::uint32_t>((hi[a] >> kBlockLog2) - region_origin_[a] + 1);
        table *= region_dims_[a];
    }
    if (table > kMaxRegionTable) {
        region_dims_[0] = region_dims_[1] = region_dims_[2] = 0;
        return;
    }
    auto region_slot = [&](const openvdb::Coord& block) {  // a block inside the table's box
        std::size_t slot = 0;
        table_slot(openvdb::Coord(block.x() >> kBlockLog2, block.y() >> kBlockLog2, block.z() >> kBlockLog2), slot);
        return slot;
    };
    // near: regions holding a block that can see a leaf node. Laid out:
    // those and the regions on their low sides, so that a stencil based
    // outside the layout reads no block of a near region.
    std::vector<char> near(table, 0);
    for (const openvdb::Coord& b : leaf_blocks)
        for (int d = 0; d < 8; ++d)
            near[region_slot(b.offsetBy(-(d >> 2 & 1), -(d >> 1 & 1), -(d & 1)))] = 1;
    regions_.assign(table, -1);
    const std::size_t sx = std::size_t(region_dims_[1]) * region_dims_[2], sy = region_dims_[2];
    for (std::size_t x = 0; x < region_dims_[0]; ++x)
        for (std::size_t y = 0; y < region_dims_[1]; ++y)
            for (std::size_t z = 0; z < region_dims_[2]; ++z)
                if (near[x * sx + y * sy + z])
                    for (int d = 0; d < 8; ++d)
                        regions_[(x - (d >> 2 & 1)) * sx + (y - (d >> 1 & 1)) * sy + (z - (d & 1))] = 0;
    std::vector<openvdb::Coord> region_block_origin;  // per region, its first block
    for (std::size_t x = 0; x < region_dims_[0]; ++x)
        for (std::size_t y = 0; y < region_dims_[1]; ++y)
            for (std::size_t z = 0; z < region_dims_[2]; ++z) {
                std::int32_t& r = regions_[(x * region_dims_[1] + y) * region_dims_[2] + z];
                if (r < 0) continue;
                r = static_cast<std::int32_t>(region_block_origin.size());
                region_block_origin.emplace_back((region_origin_.x() + int(x)) * kRegionBlocks,
                                                 (region_origin_.y() + int(y)) * kRegionBlocks,
                                                 (region_origin_.z() + int(z)) * kRegionBlocks);
            }
    region_count_ = region_block_origin.size();
    // Block n (of kBlocksPerRegion, x major) of region r.
    auto block_at = [&](std::size_t r, int n) {
        return region_block_origin[r].offsetBy(n >> 8, (n >> 4) & (kRegionBlocks - 1), n & (kRegionBlocks - 1));
    };

    // The gradient bound holds outside the layout only if everything there
    // is the background: no tile of another value reaches a region that is
    // not near a leaf node. Else it is unknown (a level set's inside, say),
    // and the bricks' cells are not measured for it.
    bool outside_is_background = true;
    visit_foreground_tiles(tree, [&](const openvdb::CoordBBox& tile) {
        const openvdb::Coord r0(tile.min().x() >> kRegionLog2, tile.min().y() >> kRegionLog2,
                                tile.min().z() >> kRegionLog2);
        const openvdb::Coord r1(tile.max().x() >> kRegionLog2, tile.max().y() >> kRegionLog2,
                                tile.max().z() >> kRegionLog2);
        for (int x = r0.x(); x <= r1.x() && outside_is_background; ++x)
            for (int y = r0.y(); y <= r1.y() && outside_is_background; ++y)
                for (int z = r0.z(); z <= r1.z() && outside_is_background; ++z) {
                    std::size_t slot;
                    if (!table_slot(openvdb::Coord(x, y, z), slot) || !near[slot]) outside_is_background = false;
                }
        return outside_is_background;
    });

    // Each block: a brick (marked 0 for now) if its stencils can see two
    // values, else the one value its eight blocks hold (tiles or background).
    blocks_ = detail::HugePageArray<std::int32_t>(region_count_ * kBlocksPerRegion);
    std::vector<double> one_value(region_count_ * kBlocksPerRegion, 0.0);
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, region_count_), [&](const tbb::blocked_range<std::size_t>& rs) {
            auto accessor = grid.getConstAccessor();
            for (std::size_t r = rs.begin(); r != rs.end(); ++r)
                for (int n = 0; n < kBlocksPerRegion; ++n) {
                    const openvdb::Coord block = block_at(r, n);
                    bool brick = false;
                    double first = 0.0;
                    for (int d = 0; d < 8 && !brick; ++d) {
                        const openvdb::Coord voxel((block.x() + (d >> 2 & 1)) * 8, (block.y() + (d >> 1 & 1)) * 8,
                                                   (block.z() + (d & 1)) * 8);
                        if (accessor.probeConstLeaf(voxel)) {
                            brick = true;
                            break;
                        }
                        const double v = accessor.getValue(voxel);
                        if (d == 0)
                            first = v;
                        else if (bits_of(v) != bits_of(first))
                            brick = true;
                    }
                    const std::size_t at = r * kBlocksPerRegion + std::size_t(n);
                    blocks_[at] = brick ? 0 : -1;
                    one_value[at] = first;
                }
        });
    // Number the bricks and the distinct values, in table order.
    std::map<std::uint64_t, std::int32_t> constant_index;
    auto constant_entry = [&](double v) {  // the block entry of value v: ~its number
        auto [it, added] = constant_index.try_emplace(bits_of(v), static_cast<std::int32_t>(constants_.size()));
        if (added) constants_.push_back(v);
        return ~it->second;
    };
    std::vector<openvdb::Coord> brick_block;
    for (std::size_t r = 0; r < region_count_; ++r)
        for (int n = 0; n < kBlocksPerRegion; ++n) {
            std::int32_t& e = blocks_[r * kBlocksPerRegion + std::size_t(n)];
            if (e == 0) {
                e = static_cast<std::int32_t>(brick_block.size());
                brick_block.push_back(block_at(r, n));
            } else {
                e = constant_entry(one_value[r * kBlocksPerRegion + std::size_t(n)]);
            }
        }
    brick_count_ = brick_block.size();
    std::vector<double>().swap(one_value);

    // Fill the bricks in two passes over the candidates: the first finds
    // those of one value (a leaf node saturated at a widened band's limit,
    // say: that value instead, no brick to read), the second writes the
    // others straight into their final place, numbered in table order, and
    // bounds their gradients where the bound can hold. Neither pass touches memory that is not kept.
    single_ = holds_only_floats(grid);
    std::vector<std::int32_t> renumbered(brick_count_);
    std::vector<double> brick_gradient2(brick_count_, 0.0);
    {
        std::vector<double> uniform_value(brick_count_);
        std::vector<char> uniform(brick_count_);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, brick_count_),
                          [&](const tbb::blocked_range<std::size_t>& bs) {
                              auto accessor = grid.getConstAccessor();
                              double scratch[kBrickValues];
                              for (std::size_t b = bs.begin(); b != bs.end(); ++b) {
                                  const BrickSources sources = brick_sources(accessor, brick_block[b]);
                                  if (own_leaf_varies(sources)) continue;  // uniform[b] stays 0
                                  fill_brick(sources, scratch);
                                  uniform[b] = one_value_in(scratch);
                                  uniform_value[b] = scratch[0];
                              }
                          });
        std::size_t kept = 0;
        for (std::size_t b = 0; b < brick_count_; ++b)
            renumbered[b] = uniform[b] ? constant_entry(uniform_value[b]) : static_cast<std::int32_t>(kept++);
        if (single_)
            floats_ = detail::HugePageArray<float>(kept * kBrickValues);
        else
            doubles_ = detail::HugePageArray<double>(kept * kBrickValues);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, brick_count_),
                          [&](const tbb::blocked_range<std::size_t>& bs) {
                              auto accessor = grid.getConstAccessor();
                              for (std::size_t b = bs.begin(); b != bs.end(); ++b) {
                                  if (renumbered[b] < 0) continue;
                                  const std::size_t at = std::size_t(renumbered[b]) * kBrickValues;
                                  const BrickSources sources = brick_sources(accessor, brick_block[b]);
                                  if (single_) {
                                      fill_brick(sources, floats_.data() + at);
                                      if (outside_is_background)
                                          brick_gradient2[b] = cell_gradient2(floats_.data() + at);
                                  } else {
                                      fill_brick(sources, doubles_.data() + at);
                                      if (outside_is_background)
                                          brick_gradient2[b] = cell_gradient2(doubles_.data() + at);
                                  }
                              }
                          });
        for (std::size_t i = 0; i < blocks_.size(); ++i)
            if (blocks_[i] >= 0) blocks_[i] = renumbered[std::size_t(blocks_[i])];
        brick_count_ = kept;
    }

    measure_extents();

    if (outside_is_background) {
        double g2 = 0.0;
        for (double v : brick_gradient2)
            g2 = std::max(g2, v);
        gradient_bound_ = std::sqrt(g2);
    }
}

void BrickedGrid::measure_extents() {
    // The cube of side k at block b holds one value iff b and the cubes of
    // side k - 1 at its seven neighbours b + (0 or 1, 0 or 1, 0 or 1) do:
    // extent(b) = 1 + the least extent of those neighbours (0 for one of
    // another value or outside the layout). Each neighbour is above b in
    // every coordinate, so in a sweep from the top of the table down, region
    // by region and block by block, they are all known before b.
    extents_.assign(blocks_.size(), 0);
    const std::size_t sx = std::size_t(region_dims_[1]) * region_dims_[2], sy = region_dims_[2];
    for (std::size_t slot = regions_.size(); slot-- > 0;) {
        const std::int32_t region = regions_[slot];
        if (region < 0) continue;
        const openvdb::Coord first_block((region_origin_.x() + int(slot / sx)) * kRegionBlocks,
                                         (region_origin_.y() + int(slot / sy % region_dims_[1])) * kRegionBlocks,
                                         (region_origin_.z() + int(slot % sy)) * kRegionBlocks);
        for (int n = kBlocksPerRegion; n-- > 0;) {
            const std::size_t at = std::size_t(region) * kBlocksPerRegion + std::size_t(n);
            const std::int32_t block = blocks_[at];
            if (block >= 0) continue;
            const openvdb::Coord b =
                first_block.offsetBy(n >> 8, (n >> 4) & (kRegionBlocks - 1), n & (kRegionBlocks - 1));
            int least = 254;
            for (int d = 1; d < 8 && least > 0; ++d) {
                const openvdb::Coord c = b.offsetBy(d >> 2 & 1, d >> 1 & 1, d & 1);
                std::size_t neighbour;
                if (!block_entry(c.x() * 8, c.y() * 8, c.z() * 8, neighbour)) {
                    least = 0;
                    break;
                }
                least = blocks_[neighbour] == block ? std::min<int>(least, extents_[neighbour]) : 0;
            }
            extents_[at] = static_cast<std::uint8_t>(1 + least);
        }
    }
}

template <class V>
double BrickedGrid::cell_gradient2(const V* brick) {
    // On a cell, each partial derivative of the trilinear interpolant is a
    // convex combination of the differences along its four edges in that
    // direction, so |grad|^2 <= dx^2 + dy^2 + dz^2 with d the largest
    // difference along each axis. Differences of values converted to
    // double, as the scalar loop below takes them; the maxima are exact, so
    // the SSE2 lanes (two cells along z at a time) give its bits.
    double most = 0.0;
#if defined(__SSE2__)
    const __m128d magnitude = _mm_castsi128_pd(_mm_set1_epi64x(0x7FFFFFFFFFFFFFFFLL));
    auto diff = [magnitude](__m128d from, __m128d to) { return _mm_and_pd(_mm_sub_pd(to, from), magnitude); };
    __m128d lanes = _mm_setzero_pd();
    for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 8; ++j) {
            const V* r00 = brick + i * 81 + j * 9;  // the rows (i, j), (i, j + 1), (i + 1, j), (i + 1, j + 1)
            const V* r01 = r00 + 9;
            const V* r10 = r00 + 81;
            const V* r11 = r10 + 9;
            for (int k = 0; k < 8; k += 2) {
                const __m128d a00 = detail::load_pair(r00 + k), b00 = detail::load_pair(r00 + k + 1);
                const __m128d a01 = detail::load_pair(r01 + k), b01 = detail::load_pair(r01 + k + 1);
                const __m128d a10 = detail::load_pair(r10 + k), b10 = detail::load_pair(r10 + k + 1);
                const __m128d a11 = detail::load_pair(r11 + k), b11 = detail::load_pair(r11 + k + 1);
                const __m128d dx = _mm_max_pd(_mm_max_pd(diff(a00, a10), diff(b00, b10)),
                                              _mm_max_pd(diff(a01, a11), diff(b01, b11)));
                const __m128d dy = _mm_max_pd(_mm_max_pd(diff(a00, a01), diff(b00, b01)),
                                              _mm_max_pd(diff(a10, a11), diff(b10, b11)));
                const __m128d dz = _mm_max_pd(_mm_max_pd(diff(a00, b00), diff(a01, b01)),
                                              _mm_max_pd(diff(a10, b10), diff(a11, b11)));
                const __m128d sum =
                    _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
                lanes = _mm_max_pd(lanes, sum);
            }
        }
    most = std::max(_mm_cvtsd_f64(lanes), _mm_cvtsd_f64(_mm_unpackhi_pd(lanes, lanes)));
#else
    for (int i = 0; i < 8; ++i)
        for (int j = 0; j < 8; ++j)
            for (int k = 0; k < 8; ++k) {
                const V* c = brick + i * 81 + j * 9 + k;
                auto diff = [&](int from, int to) { return std::fabs(double(c[to]) - double(c[from])); };
                const double dx = std::max(std::max(diff(0, 81), diff(1, 82)), std::max(diff(9, 90), diff(10, 91)));
                const double dy = std::max(std::max(diff(0, 9), diff(1, 10)), std::max(diff(81, 90), diff(82, 91)));
                const double dz = std::max(std::max(diff(0, 1), diff(9, 10)), std::max(diff(81, 82), diff(90, 91)));
                most = std::max(most, dx * dx + dy * dy + dz * dz);
            }
#endif
    return most;
}

std::size_t BrickedGrid::memory_bytes() const {
    return regions_.size() * sizeof(std::int32_t) + blocks_.size() * sizeof(std::int32_t) + extents_.size() +
           constants_.size() * sizeof(double) + floats_.size() * sizeof(float) + doubles_.size() * sizeof(double);
}

}  // namespace tetstream

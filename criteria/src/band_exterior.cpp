// tetstream — distances beyond a narrow band; see band_exterior.h.
#include "tetstream/criteria/band_exterior.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

namespace tetstream {
namespace {

/// The squared distance between two boxes (0 where they overlap), with
/// operations monotone in every coordinate.
[[gnu::always_inline]] inline double squared_gap(const BandExterior::Box& a, const BandExterior::Box& b) {
    double sum = 0.0;
    for (int axis = 0; axis < 3; ++axis) {
        const double gap = std::max({0.0, b[axis] - a[axis + 3], a[axis] - b[axis + 3]});
        sum += gap * gap;
    }
    return sum;
}

/// True if nothing in a region whose values are at least `least` and
/// whose box is `region` can lie within r of `box`: r - least <= 0, or the
/// gap at least r - least.
[[gnu::always_inline]] inline bool out_of_reach(const BandExterior::Box& region, double least, const BandExterior::Box& box, double r) {
    const double slack = r - least;
    return !(slack > 0.0) || squared_gap(region, box) >= slack * slack;
}

}  // namespace

BandExterior::Box BandExterior::world_box(const openvdb::CoordBBox& index) const {
    Box box{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
            std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
            -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    const openvdb::Coord lo = index.min(), hi = index.max();
    for (int corner = 0; corner < (uniform_ ? 2 : 8); ++corner) {
        const openvdb::Coord c = uniform_ ? (corner ? hi : lo)
                                          : openvdb::Coord((corner & 1) ? hi.x() : lo.x(), (corner & 2) ? hi.y() : lo.y(),
                                                           (corner & 4) ? hi.z() : lo.z());
        const openvdb::Vec3d w = position(c);
        for (int axis = 0; axis < 3; ++axis) {
            box[axis] = std::min(box[axis], w[axis]);
            box[axis + 3] = std::max(box[axis + 3], w[axis]);
        }
    }
    // t + s i is monotone in i, so a uniform map's corners bound every
    // voxel's computed position. Another affine map takes the index box's
    // corners to the corners of a box containing every voxel: widened by
    // far more than the rounding of one voxel's position.
    if (uniform_) return box;
    double extent = 0.0;
    for (int axis = 0; axis < 3; ++axis)
        extent = std::max({extent, std::fabs(box[axis]), std::fabs(box[axis + 3])});
    const double margin = 1e-9 * extent + std::numeric_limits<double>::min();
    for (int axis = 0; axis < 3; ++axis) {
        box[axis] -= margin;
        box[axis + 3] += margin;
    }
    return box;
}

namespace {

/// The greatest float at most x (x finite and non-negative).
float float_below(double x) {
    float f = static_cast<float>(x);
    if (static_cast<double>(f) > x) f = std::nextafter(f, 0.0f);
    return f;
}

/// The 2^3 sub-block (0..63) of a leaf voxel offset (0..511).
int sub_block_of(openvdb::Index offset) {
    const int x = int(offset >> 6), y = int(offset >> 3) & 7, z = int(offset) & 7;
    return (x >> 1) << 4 | (y >> 1) << 2 | (z >> 1);
}

}  // namespace

BandExterior::BandExterior(const openvdb::DoubleGrid& grid)
    : grid_(&grid), background_(std::fabs(grid.background())) {
    if (auto m = grid.transform().constMap<openvdb::math::UniformScaleMap>()) {
        uniform_ = true;
        scale_ = m->getScale()[0];
    } else if (auto mt = grid.transform().constMap<openvdb::math::UniformScaleTranslateMap>()) {
        uniform_ = true;
        scale_ = mt->getScale()[0];
        translation_ = mt->getTranslation();
    }
    index_leaves();
    index_tiles();
    group_into_cells();
}

void BandExterior::index_leaves() {
    for (auto leaf = grid_->tree().cbeginLeaf(); leaf; ++leaf) {
        double least = std::numeric_limits<double>::infinity();
        float sub[64];
        std::fill(std::begin(sub), std::end(sub), std::numeric_limits<float>::infinity());
        for (auto v = leaf->cbeginValueOn(); v; ++v) {
            const double value = std::fabs(*v);
            if (!(value < background_)) continue;
            least = std::min(least, value);
            float& s = sub[sub_block_of(v.pos())];
            s = std::min(s, float_below(value));
        }
        if (!(least < background_)) continue;
        blocks_.push_back(
            {world_box(leaf->getNodeBoundingBox()), least, &*leaf, static_cast<std::uint32_t>(sub_least_.size())});
        sub_least_.insert(sub_least_.end(), std::begin(sub), std::end(sub));
        // Then the least of each octant (4^3 voxels, 2^3 sub-blocks; octant
        // o = 4 (i >> 1) + 2 (j >> 1) + (k >> 1) of sub-block (i, j, k)).
        float octant[8];
        std::fill(std::begin(octant), std::end(octant), std::numeric_limits<float>::infinity());
        for (int i = 0; i < 64; ++i)
            octant[octant_of_sub(i)] = std::min(octant[octant_of_sub(i)], sub[i]);
        sub_least_.insert(sub_least_.end(), std::begin(octant), std::end(octant));
    }
}

void BandExterior::index_tiles() {
    auto tile = grid_->tree().cbeginValueOn();
    tile.setMaxDepth(openvdb::DoubleTree::ValueOnCIter::LEAF_DEPTH - 1);  // tiles only
    for (; tile; ++tile) {
        if (!(std::fabs(*tile) < background_)) continue;
        openvdb::CoordBBox bbox;
        tile.getBoundingBox(bbox);
        const bool large = bbox.dim().x() > (1 << kCellLog2);
        (large ? large_ : blocks_).push_back({world_box(bbox), std::fabs(*tile), nullptr, 0, bbox.min()});
    }
}

void BandExterior::group_into_cells() {
    // Blocks grouped by the 16^3 cell of their first voxel (they are leaf
    // nodes or 8^3 tiles, aligned within one cell); a tile larger than a
    // cell is in large_, which every query reads.
    auto key_of = [&](const Block& b) {
        const openvdb::Coord origin = b.leaf ? b.leaf->origin() : b.tile_origin;
        return CellKey{origin.x() >> kCellLog2, origin.y() >> kCellLog2, origin.z() >> kCellLog2};
    };
    std::vector<std::pair<CellKey, std::uint32_t>> keyed;
    keyed.reserve(blocks_.size());
    for (std::uint32_t b = 0; b < blocks_.size(); ++b)
        keyed.emplace_back(key_of(blocks_[b]), b);
    std::sort(keyed.begin(), keyed.end(), [](const auto& p, const auto& q) {
        return std::tie(p.first.x, p.first.y, p.first.z, p.second) < std::tie(q.first.x, q.first.y, q.first.z, q.second);
    });
    std::vector<Block> sorted;
    sorted.reserve(blocks_.size());
    std::vector<CellKey> keys;
    for (const auto& [key, b] : keyed) {
        sorted.push_back(blocks_[b]);
        const Block& block = sorted.back();
        if (keys.empty() || !(keys.back() == key)) {
            keys.push_back(key);
            cells_.push_back({block.world, block.least, static_cast<std::uint32_t>(sorted.size() - 1), 0});
        }
        Cell& cell = cells_.back();
        ++cell.count;
        for (int axis = 0; axis < 3; ++axis) {
            cell.world[axis] = std::min(cell.world[axis], block.world[axis]);
            cell.world[axis + 3] = std::max(cell.world[axis + 3], block.world[axis + 3]);
        }
        cell.least = std::min(cell.least, block.least);
    }
    blocks_ = std::move(sorted);
    index_cells(keys);
}

void BandExterior::index_cells(const std::vector<CellKey>& keys) {
    if (keys.empty()) return;
    std::int64_t lo[3] = {keys[0].x, keys[0].y, keys[0].z}, hi[3] = {lo[0], lo[1], lo[2]};
    for (const CellKey& k : keys) {
        const std::int64_t c[3] = {k.x, k.y, k.z};
        for (int axis = 0; axis < 3; ++axis) {
            lo[axis] = std::min(lo[axis], c[axis]);
            hi[axis] = std::max(hi[axis], c[axis]);
        }
    }
    const double entries = double(hi[0] - lo[0] + 1) * double(hi[1] - lo[1] + 1) * double(hi[2] - lo[2] + 1);
    // A dense table while it is at most 16 MiB and 64 entries a cell.
    if (entries <= double(std::size_t(4) << 20) && entries <= 64.0 * double(keys.size())) {
        for (int axis = 0; axis < 3; ++axis) {
            dense_origin_[axis] = static_cast<std::int32_t>(lo[axis]);
            dense_size_[axis] = static_cast<std::int32_t>(hi[axis] - lo[axis] + 1);
        }
        dense_.assign(static_cast<std::size_t>(entries), -1);
        for (int axis = 0; axis < 3; ++axis)
            super_size_[axis] = (dense_size_[axis] + 7) >> 3;
        supers_.assign(std::size_t(super_size_[0]) * std::size_t(super_size_[1]) * std::size_t(super_size_[2]),
                       Super{{}, std::numeric_limits<double>::infinity()});
        for (std::size_t c = 0; c < keys.size(); ++c) {
            const std::int64_t x = keys[c].x - lo[0], y = keys[c].y - lo[1], z = keys[c].z - lo[2];
            dense_[std::size_t((x * dense_size_[1] + y) * dense_size_[2] + z)] = static_cast<std::int32_t>(c);
            Super& sup = supers_[std::size_t((((x >> 3) * super_size_[1]) + (y >> 3)) * super_size_[2] + (z >> 3))];
            if (!(sup.least < std::numeric_limits<double>::infinity())) sup.world = cells_[c].world;
            for (int axis = 0; axis < 3; ++axis) {
                sup.world[axis] = std::min(sup.world[axis], cells_[c].world[axis]);
                sup.world[axis + 3] = std::max(sup.world[axis + 3], cells_[c].world[axis + 3]);
            }
            sup.least = std::min(sup.least, cells_[c].least);
        }
        return;
    }
    for (std::size_t c = 0; c < keys.size(); ++c)
        sparse_.emplace(keys[c], static_cast<std::uint32_t>(c));
}

bool BandExterior::block_reaches(const Block& b, const Box& box, double r) const {
    if (out_of_reach(b.world, b.least, box, r)) return false;
    if (!b.leaf) return true;  // a tile: its value holds at the point of its box nearest to `box`
    const openvdb::Coord origin = b.leaf->origin();
    const float* sub_least = sub_least_.data() + b.sub_least;
    if (!uniform_) {
        for (int sub = 0; sub < 64; ++sub) {
            if (!(sub_least[sub] < r)) continue;
            const openvdb::Coord lo = origin.offsetBy((sub >> 4) * 2, (sub >> 2 & 3) * 2, (sub & 3) * 2);
            if (out_of_reach(sub_block_box(lo), sub_least[sub], box, r)) continue;
            if (voxels_reach(*b.leaf, sub, box, r)) return true;
        }
        return false;
    }
    // A uniform map's sub-block boxes are products of intervals: the squared
    // gap along each axis is worked out once for each of the four, and a
    // sub-block's is their sum in squared_gap's order (the same bits).
    // So is a voxel's, from the squared gap of each of its coordinates, and
    // an octant's (two sub-blocks a side), which prunes eight sub-blocks at
    // once: an octant's interval holds its sub-blocks' (the voxels' computed
    // coordinates are monotone along an axis), its least is their least,
    // so where its test fails theirs do, bit for bit.
    double gap2[3][4], voxel_gap2[3][8], octant_gap2[3][2];
    for (int axis = 0; axis < 3; ++axis) {
        double x[8];
        for (int k = 0; k < 8; ++k) {
            x[k] = translation_[axis] + scale_ * (origin[axis] + k);
            const double gap = std::max({0.0, x[k] - box[axis + 3], box[axis] - x[k]});
            voxel_gap2[axis][k] = gap * gap;
        }
        auto interval_gap2 = [&](double from, double to) {
            const double lo = std::min(from, to), hi = std::max(from, to);
            const double gap = std::max({0.0, lo - box[axis + 3], box[axis] - hi});
            return gap * gap;
        };
        for (int k = 0; k < 4; ++k)
            gap2[axis][k] = interval_gap2(x[2 * k], x[2 * k + 1]);
        for (int h = 0; h < 2; ++h)
            octant_gap2[axis][h] = interval_gap2(x[4 * h], x[4 * h + 3]);
    }
    const auto& buffer = b.leaf->buffer();
    const auto& mask = b.leaf->getValueMask();
    const float* octant_least = sub_least + 64;
    for (int octant = 0; octant < 8; ++octant) {
        const double octant_slack = r - double(octant_least[octant]);
        if (!(octant_slack > 0.0)) continue;
        const int oi = octant >> 2, oj = octant >> 1 & 1, ok = octant & 1;
        if (0.0 + octant_gap2[0][oi] + octant_gap2[1][oj] + octant_gap2[2][ok] >= octant_slack * octant_slack)
            continue;
        for (int n = 0; n < 8; ++n) {
            const int i = 2 * oi + (n >> 2), j = 2 * oj + (n >> 1 & 1), k = 2 * ok + (n & 1);
            const int sub = i << 4 | j << 2 | k;
            const double slack = r - double(sub_least[sub]);
            if (!(slack > 0.0)) continue;
            if (0.0 + gap2[0][i] + gap2[1][j] + gap2[2][k] >= slack * slack) continue;
            for (int v = 0; v < 8; ++v) {
                const int x = 2 * i + (v >> 2), y = 2 * j + (v >> 1 & 1), z = 2 * k + (v & 1);
                const openvdb::Index offset = openvdb::Index(x << 6 | y << 3 | z);
                if (!mask.isOn(offset)) continue;
                const double value = std::fabs(buffer[offset]);
                const double voxel_slack = r - value;
                if (!(value < background_) || !(voxel_slack > 0.0)) continue;
                if (0.0 + voxel_gap2[0][x] + voxel_gap2[1][y] + voxel_gap2[2][z] < voxel_slack * voxel_slack)
                    return true;
            }
        }
    }
    return false;
}

BandExterior::Box BandExterior::sub_block_box(const openvdb::Coord& lo) const {
    if (!uniform_) return world_box(openvdb::CoordBBox(lo, lo.offsetBy(1)));
    const openvdb::Vec3d a = position(lo), b = position(lo.offsetBy(1));
    return {std::min(a[0], b[0]), std::min(a[1], b[1]), std::min(a[2], b[2]),
            std::max(a[0], b[0]), std::max(a[1], b[1]), std::max(a[2], b[2])};
}

bool BandExterior::voxels_reach(const openvdb::DoubleTree::LeafNodeType& leaf, int sub, const Box& box,
                                double r) const {
    const int x0 = (sub >> 4) * 2, y0 = (sub >> 2 & 3) * 2, z0 = (sub & 3) * 2;
    for (int i = 0; i < 8; ++i) {
        const openvdb::Index offset = openvdb::Index((x0 + (i >> 2)) << 6 | (y0 + (i >> 1 & 1)) << 3 | (z0 + (i & 1)));
        if (!leaf.isValueOn(offset)) continue;
        const double value = std::fabs(leaf.getValue(offset));
        const double slack = r - value;
        if (!(value < background_) || !(slack > 0.0)) continue;
        const openvdb::Vec3d x = position(leaf.offsetToGlobalCoord(offset));
        const Box point{x[0], x[1], x[2], x[0], x[1], x[2]};
        if (squared_gap(point, box) < slack * slack) return true;
    }
    return false;
}

void BandExterior::index_range(const Box& box, double r, double (&lo)[3], double (&hi)[3]) const {
    for (int axis = 0; axis < 3; ++axis) {
        lo[axis] = std::numeric_limits<double>::infinity();
        hi[axis] = -std::numeric_limits<double>::infinity();
    }
    for (int corner = 0; corner < (uniform_ ? 2 : 8); ++corner) {
        openvdb::Vec3d i;
        if (uniform_) {
            for (int axis = 0; axis < 3; ++axis)
                i[axis] = ((corner ? box[axis + 3] + r : box[axis] - r) - translation_[axis]) / scale_;
        } else {
            i = grid_->worldToIndex(openvdb::Vec3d((corner & 1) ? box[3] + r : box[0] - r,
                                                   (corner & 2) ? box[4] + r : box[1] - r,
                                                   (corner & 4) ? box[5] + r : box[2] - r));
        }
        for (int axis = 0; axis < 3; ++axis) {
            lo[axis] = std::min(lo[axis], i[axis]);
            hi[axis] = std::max(hi[axis], i[axis]);
        }
    }
}

bool BandExterior::reaches(const Box& box, double r) const {
    if (!(r > 0.0)) return false;
    // The cells that can hold a voxel within r of the box: the index box of
    // the box widened by r (the corners' images), and a voxel more.
    double lo[3], hi[3];
    index_range(box, r, lo, hi);
    double span = 1.0;
    std::int32_t from[3], to[3];
    for (int axis = 0; axis < 3; ++axis) {
        const double limit = 0x1p30;
        from[axis] = static_cast<std::int32_t>(std::clamp(std::floor(lo[axis]) - 1.0, -limit, limit)) >> kCellLog2;
        to[axis] = static_cast<std::int32_t>(std::clamp(std::ceil(hi[axis]) + 1.0, -limit, limit)) >> kCellLog2;
        span *= double(to[axis] - from[axis] + 1);
    }
    auto cell_reaches = [&](const Cell& c) {
        if (out_of_reach(c.world, c.least, box, r)) return false;
        for (std::uint32_t b = c.first; b < c.first + c.count; ++b)
            if (block_reaches(blocks_[b], box, r)) return true;
        return false;
    };
    for (const Block& b : large_)
        if (block_reaches(b, box, r)) return true;
    // Every cell is visited when the range would visit more.
    if (span > double(cells_.size())) {
        for (const Cell& cell : cells_)
            if (cell_reaches(cell)) return true;
        return false;
    }
    if (dense_.empty()) {
        for (std::int32_t x = from[0]; x <= to[0]; ++x)
            for (std::int32_t y = from[1]; y <= to[1]; ++y)
                for (std::int32_t z = from[2]; z <= to[2]; ++z) {
                    const Cell* cell = find_cell(CellKey{x, y, z});
                    if (cell && cell_reaches(*cell)) return true;
                }
        return false;
    }
    // The dense table: the range clipped to it, and 8^3 cells at a time
    // skipped by their union's box and least value.
    std::int32_t lo_cell[3], hi_cell[3];
    for (int axis = 0; axis < 3; ++axis) {
        lo_cell[axis] = std::max(from[axis] - dense_origin_[axis], 0);
        hi_cell[axis] = std::min(to[axis] - dense_origin_[axis], dense_size_[axis] - 1);
        if (lo_cell[axis] > hi_cell[axis]) return false;
    }
    for (std::int32_t sx = lo_cell[0] >> 3; sx <= hi_cell[0] >> 3; ++sx)
        for (std::int32_t sy = lo_cell[1] >> 3; sy <= hi_cell[1] >> 3; ++sy)
            for (std::int32_t sz = lo_cell[2] >> 3; sz <= hi_cell[2] >> 3; ++sz) {
                const Super& sup =
                    supers_[std::size_t((std::size_t(sx) * std::size_t(super_size_[1]) + std::size_t(sy)) *
                                            std::size_t(super_size_[2]) +
                                        std::size_t(sz))];
                if (out_of_reach(sup.world, sup.least, box, r)) continue;
                for (std::int32_t x = std::max(lo_cell[0], sx << 3); x <= std::min(hi_cell[0], (sx << 3) + 7); ++x)
                    for (std::int32_t y = std::max(lo_cell[1], sy << 3); y <= std::min(hi_cell[1], (sy << 3) + 7);
                         ++y)
                        for (std::int32_t z = std::max(lo_cell[2], sz << 3);
                             z <= std::min(hi_cell[2], (sz << 3) + 7); ++z) {
                            const std::int32_t c =
                                dense_[std::size_t((std::size_t(x) * std::size_t(dense_size_[1]) + std::size_t(y)) *
                                                       std::size_t(dense_size_[2]) +
                                                   std::size_t(z))];
                            if (c >= 0 && cell_reaches(cells_[std::size_t(c)])) return true;
                        }
            }
    return false;
}

}  // namespace tetstream

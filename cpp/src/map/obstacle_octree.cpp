#include <closerange/map/obstacle_octree.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace closerange::map {
namespace {

constexpr int kTreeDepth = 16;
constexpr uint8_t kUnknown = 0, kFree = 1, kOccupied = 2, kMixed = 3;  // node codes of the pyramid

void check_cells(const Lattice& lattice, const OctreeCells& cells) {
  if (cells.occupied == nullptr) throw std::invalid_argument("octree: the occupied set is required");
  if (cells.occupied->size() != lattice.size()) {
    throw std::invalid_argument("octree: occupied set has " + std::to_string(cells.occupied->size()) +
                                " cells, the lattice " + std::to_string(lattice.size()));
  }
  if (cells.free != nullptr && cells.free->size() != lattice.size()) {
    throw std::invalid_argument("octree: free set has " + std::to_string(cells.free->size()) + " cells, the lattice " +
                                std::to_string(lattice.size()));
  }
}

//! One level of the code pyramid: blocks of 2^level cells, indexed in key space (key >> level).
struct Level {
  Vec3i lo;    // first block (key >> level) per axis
  Vec3i dims;  // blocks per axis
  std::vector<uint8_t> code;
  std::size_t index(const Vec3i& b) const {
    const Vec3i rel = b - lo;
    return (static_cast<std::size_t>(rel.z()) * dims.y() + rel.y()) * dims.x() + rel.x();
  }
  bool contains(const Vec3i& b) const {
    const Vec3i rel = b - lo;
    return (rel.array() >= 0).all() && (rel.array() < dims.array()).all();
  }
};

std::vector<Level> build_pyramid(const Lattice& lattice, const OctreeCells& cells) {
  std::vector<Level> levels(kTreeDepth + 1);
  const Vec3i key_lo = lattice.min_cell().array() + Lattice::kKeyOffset;
  const Vec3i key_hi = key_lo + lattice.dims() - Vec3i::Ones();
  Level& base = levels[0];
  base.lo = key_lo;
  base.dims = lattice.dims();
  const std::size_t n = lattice.size();
  base.code.resize(n);
  const uint8_t* occ = cells.occupied->data();
  if (cells.free != nullptr) {
    const uint8_t* fr = cells.free->data();
    for (std::size_t k = 0; k < n; ++k) {
      base.code[k] = occ[k] != 0 ? kOccupied : (fr[k] != 0 ? kFree : kUnknown);
    }
  } else {
    for (std::size_t k = 0; k < n; ++k) base.code[k] = occ[k] != 0 ? kOccupied : kUnknown;
  }
  for (int l = 1; l <= kTreeDepth; ++l) {
    const Level& child = levels[l - 1];
    Level& level = levels[l];
    level.lo = Vec3i(key_lo.x() >> l, key_lo.y() >> l, key_lo.z() >> l);
    const Vec3i hi(key_hi.x() >> l, key_hi.y() >> l, key_hi.z() >> l);
    level.dims = hi - level.lo + Vec3i::Ones();
    level.code.assign(static_cast<std::size_t>(level.dims.prod()), kUnknown);
    std::size_t out = 0;
    for (int z = level.lo.z(); z <= hi.z(); ++z) {
      for (int y = level.lo.y(); y <= hi.y(); ++y) {
        for (int x = level.lo.x(); x <= hi.x(); ++x, ++out) {
          uint8_t first = 0, all_same = 1;
          for (int c = 0; c < 8; ++c) {
            const Vec3i cb(2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + ((c >> 2) & 1));
            const uint8_t code = child.contains(cb) ? child.code[child.index(cb)] : kUnknown;
            if (c == 0) first = code;
            all_same &= static_cast<uint8_t>(code == first);
          }
          level.code[out] = (all_same && first != kMixed) ? first : kMixed;
        }
      }
    }
  }
  return levels;
}

//! An OcTree that can be assembled node by node (OctoMap keeps `root` protected).
class AssembledOcTree : public octomap::OcTree {
 public:
  explicit AssembledOcTree(double resolution) : octomap::OcTree(resolution) {}

  void assemble(const std::vector<Level>& levels) {
    clear();
    const Level& top = levels[kTreeDepth];
    const uint8_t code = top.code.at(0);
    if (code == kUnknown) return;
    root = new octomap::OcTreeNode();
    tree_size = 1;
    size_changed = true;
    if (code == kMixed) {
      assemble_node(root, levels, kTreeDepth, Vec3i::Zero());
    } else {
      root->setLogOdds(log_odds(code));
    }
  }

 private:
  float log_odds(uint8_t code) const { return code == kOccupied ? clamping_thres_max : clamping_thres_min; }

  void assemble_node(octomap::OcTreeNode* node, const std::vector<Level>& levels, int level, const Vec3i& block) {
    const Level& below = levels[level - 1];
    float max_child = -std::numeric_limits<float>::infinity();
    for (unsigned c = 0; c < 8; ++c) {
      const Vec3i cb(2 * block.x() + (c & 1), 2 * block.y() + ((c >> 1) & 1), 2 * block.z() + ((c >> 2) & 1));
      if (!below.contains(cb)) continue;
      const uint8_t code = below.code[below.index(cb)];
      if (code == kUnknown) continue;
      octomap::OcTreeNode* child = createNodeChild(node, c);
      if (code == kMixed) {
        assemble_node(child, levels, level - 1, cb);
      } else {
        child->setLogOdds(log_odds(code));
      }
      max_child = std::max(max_child, child->getLogOdds());
    }
    node->setLogOdds(max_child);
  }
};

}  // namespace

ObstacleOctree::ObstacleOctree(const Lattice& lattice, const OctreeCells& cells) {
  check_cells(lattice, cells);
  auto tree = std::make_unique<AssembledOcTree>(lattice.resolution());
  tree->assemble(build_pyramid(lattice, cells));
  tree_ = std::move(tree);
}

std::string ObstacleOctree::to_bt_bytes() const {
  std::ostringstream out(std::ios::binary);
  if (!tree_->writeBinaryConst(out)) throw std::runtime_error("octree: OctoMap could not serialise the tree");
  return out.str();
}

void ObstacleOctree::write_bt(const std::filesystem::path& path) const {
  // Write to a temporary name and rename, so that a reader never sees half a file.
  const std::filesystem::path tmp = path.string() + ".part";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path.string() + ": cannot open for writing");
    const std::string bytes = to_bt_bytes();
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error(path.string() + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": cannot write (" + ec.message() + ")");
}

std::unique_ptr<octomap::OcTree> build_octree_reference(const Lattice& lattice, const OctreeCells& cells) {
  check_cells(lattice, cells);
  auto tree = std::make_unique<octomap::OcTree>(lattice.resolution());
  const float occupied = tree->getClampingThresMaxLog(), free = tree->getClampingThresMinLog();
  for (std::size_t k = 0; k < lattice.size(); ++k) {
    const bool occ = (*cells.occupied)[k] != 0;
    const bool fr = cells.free != nullptr && (*cells.free)[k] != 0;
    if (!occ && !fr) continue;
    const auto key = lattice.octomap_key(lattice.cell(k));
    tree->setNodeValue(octomap::OcTreeKey(key.x(), key.y(), key.z()), occ ? occupied : free, /*lazy_eval=*/true);
  }
  tree->updateInnerOccupancy();
  tree->prune();
  return tree;
}

OctreeMasks masks_of(const octomap::OcTree& tree, const Lattice& lattice) {
  const double r = lattice.resolution();
  if (std::abs(tree.getResolution() - r) > 1e-9 * r) {
    std::ostringstream msg;
    msg << "octree resolution " << tree.getResolution() << " m differs from the lattice's " << r << " m";
    throw std::invalid_argument(msg.str());
  }
  OctreeMasks masks;
  masks.occupied.assign(lattice.size(), 0);
  masks.free.assign(lattice.size(), 0);
  const Vec3i lo = lattice.min_cell(), hi = lattice.min_cell() + lattice.dims() - Vec3i::Ones();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const int span = 1 << (kTreeDepth - static_cast<int>(it.getDepth()));
    const octomap::point3d c = it.getCoordinate();
    // First cell of the leaf: its lower corner is centre − span·r/2, a whole number of cells.
    const Vec3i first(static_cast<int>(std::lround(c.x() / r - 0.5 * span)),
                      static_cast<int>(std::lround(c.y() / r - 0.5 * span)),
                      static_cast<int>(std::lround(c.z() / r - 0.5 * span)));
    const bool occupied = tree.isNodeOccupied(*it);
    VoxelMask& target = occupied ? masks.occupied : masks.free;
    const Vec3i a = first.cwiseMax(lo), b = (first + Vec3i::Constant(span - 1)).cwiseMin(hi);
    const std::size_t inside =
        (b.array() >= a.array()).all() ? static_cast<std::size_t>((b - a + Vec3i::Ones()).prod()) : 0;
    masks.outside_cells += static_cast<std::size_t>(span) * span * span - inside;
    if (inside == 0) continue;
    for (int z = a.z(); z <= b.z(); ++z)
      for (int y = a.y(); y <= b.y(); ++y) {
        const std::size_t row = lattice.index(Vec3i(a.x(), y, z));
        std::fill_n(target.begin() + static_cast<std::ptrdiff_t>(row), b.x() - a.x() + 1, uint8_t{1});
      }
  }
  return masks;
}

OctreeMasks read_bt(const std::filesystem::path& path, const Lattice& lattice) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::string first_line;
  std::getline(in, first_line);
  if (first_line.rfind("# Octomap OcTree binary file", 0) != 0) {
    throw std::runtime_error(path.string() + ": not an OctoMap .bt file (first line '" + first_line.substr(0, 40) + "')");
  }
  in.seekg(0);
  octomap::OcTree tree(lattice.resolution());
  if (!tree.readBinary(in)) throw std::runtime_error(path.string() + ": OctoMap cannot read this .bt file");
  try {
    return masks_of(tree, lattice);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
}

FrameOctreePaths frame_octree_paths(const std::filesystem::path& dir, int frame) {
  char stem[32];
  std::snprintf(stem, sizeof stem, "%06d", frame);
  return {dir / (std::string(stem) + ".bt"), dir / (std::string(stem) + ".measured.bt"),
          dir / (std::string(stem) + ".reach.bt")};
}

FrameOctreePaths write_frame_octrees(const std::filesystem::path& dir, int frame, const Lattice& lattice,
                                     const FrameSets& sets) {
  if (sets.obstacle == nullptr || sets.measured == nullptr || sets.free == nullptr) {
    throw std::invalid_argument("write_frame_octrees: obstacle, measured and free sets are required");
  }
  FrameOctreePaths paths = frame_octree_paths(dir, frame);
  ObstacleOctree(lattice, {sets.obstacle, sets.free}).write_bt(paths.obstacle);
  ObstacleOctree(lattice, {sets.measured, nullptr}).write_bt(paths.measured);
  if (sets.reachable != nullptr) {
    ObstacleOctree(lattice, {sets.reachable, nullptr}).write_bt(paths.reach);
  } else {
    paths.reach.clear();
  }
  return paths;
}

}  // namespace closerange::map

#include <closerange/fuse/fusion.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <stdexcept>

namespace closerange::fuse {
namespace {

void check_sizes(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors) {
  if (reachable.size() != lattice.size()) {
    throw std::invalid_argument("fuse: reachable set C(t) has " + std::to_string(reachable.size()) +
                                " cells, the lattice " + std::to_string(lattice.size()));
  }
  if (sensors.size() > 255)
    throw std::invalid_argument("fuse: at most 255 sensors (got " + std::to_string(sensors.size()) + ")");
  for (const SensorSetsView& s : sensors) {
    const std::pair<const char*, const VoxelMask*> sets[] = {{"P", s.P}, {"O", s.O}, {"F", s.F}};
    for (const auto& [set_name, mask] : sets) {
      if (mask != nullptr && mask->size() != lattice.size()) {
        throw std::invalid_argument("fuse: sensor '" + s.name + "' set " + set_name + " has " +
                                    std::to_string(mask->size()) + " cells, the lattice " +
                                    std::to_string(lattice.size()));
      }
    }
  }
}

struct Inputs {
  std::vector<const uint8_t*> free;                     // F_j of every sensor that certifies free space
  std::vector<std::array<const uint8_t*, 3>> obstacle;  // {P_i, O_i, F_i} of every sensor whose obstacles count
};

Inputs select_inputs(const std::vector<SensorSetsView>& sensors, const FusionConfig& config, FusionResult& result) {
  Inputs in;
  for (const SensorSetsView& s : sensors) {
    if (s.stale) result.stale_sensors.push_back(s.name);
    const bool keep_obstacles = !s.stale || config.stale == StalePolicy::keep_obstacles;
    const uint8_t* F = (!s.stale && s.F != nullptr) ? s.F->data() : nullptr;  // stale: no free space
    if (F != nullptr) in.free.push_back(F);
    if (keep_obstacles && (s.P != nullptr || s.O != nullptr)) {
      in.obstacle.push_back({s.P ? s.P->data() : nullptr, s.O ? s.O->data() : nullptr, F});
    }
  }
  return in;
}

//! acc[k] += (mask[k] != 0). Kept out of line: inlined, GCC fuses it across sensors into a
//! scalar loop (measured 2× slower at 0.02 m).
__attribute__((noinline)) void count_members(uint8_t* __restrict acc, const uint8_t* __restrict mask, std::size_t len) {
  for (std::size_t k = 0; k < len; ++k) acc[k] = static_cast<uint8_t>(acc[k] + (mask[k] != 0));
}

//! The sensors' part of eq. 3–4 on the cells [begin, begin + len): per cell the number of sensors
//! certifying it free, whether some Õ_i holds it, whether some P_i does (before the intersection with C).
void block_sets(const Inputs& in, std::size_t begin, std::size_t len, uint8_t* __restrict free_count,
                uint8_t* __restrict obstacle, uint8_t* __restrict measured) {
  std::fill_n(free_count, len, uint8_t{0});
  std::fill_n(obstacle, len, uint8_t{0});
  std::fill_n(measured, len, uint8_t{0});
  for (const uint8_t* F : in.free) count_members(free_count, F + begin, len);
  for (const auto& [P, O, F] : in.obstacle) {
    if (O != nullptr) {
      const uint8_t* o = O + begin;
      if (F != nullptr) {
        // Õ_i = O_i minus what some *other* sensor certifies free: count of F_j over j ≠ i is zero.
        const uint8_t* f = F + begin;
        for (std::size_t k = 0; k < len; ++k) {
          const uint8_t others_free = static_cast<uint8_t>(free_count[k] - (f[k] != 0));
          obstacle[k] |= static_cast<uint8_t>((o[k] != 0) & (others_free == 0));
        }
      } else {
        for (std::size_t k = 0; k < len; ++k) obstacle[k] |= static_cast<uint8_t>((o[k] != 0) & (free_count[k] == 0));
      }
    }
    if (P != nullptr) {
      const uint8_t* p = P + begin;
      for (std::size_t k = 0; k < len; ++k) measured[k] |= static_cast<uint8_t>(p[k] != 0);
    }
  }
}

//! The counts of a result from its set sizes (|C|, |O|, |M|, |F|).
//! The counts of a fused result (FusionResult or FusedBits) from |C|, |O|, |M| and |F|.
template <class Fused>
void set_counts(Fused& result, std::size_t reach, std::size_t obstacle, std::size_t measured, std::size_t free) {
  result.reachable_voxels = reach;
  result.obstacle_voxels = obstacle;
  result.measured_voxels = measured;
  result.occluded_voxels = obstacle - measured;
  result.free_voxels = free;
  result.unknown_voxels = reach - obstacle - free;
}

//! Members of a word: the popcnt instruction where the CPU has it (the x86-64 baseline has none, and fuse::popcount
//! takes about 12 instructions), so that the per-word loops below are compiled both ways and picked once at run time.
template <bool kHardware>
[[gnu::always_inline]] inline std::size_t members(uint64_t x) {
  if constexpr (kHardware) {
    return static_cast<std::size_t>(__builtin_popcountll(x));
  } else {
    return popcount(x);
  }
}

#if defined(__GNUC__) && defined(__x86_64__)
bool has_popcnt() {
  static const bool yes = __builtin_cpu_supports("popcnt");
  return yes;
}
#define CLOSERANGE_POPCNT_TARGET [[gnu::target("popcnt")]]
#else
bool has_popcnt() { return false; }
#define CLOSERANGE_POPCNT_TARGET
#endif

struct Counts {
  std::size_t reach = 0, obstacle = 0, measured = 0, free = 0;
  Counts& operator+=(const Counts& o) {
    reach += o.reach, obstacle += o.obstacle, measured += o.measured, free += o.free;
    return *this;
  }
};

//! Eq. 3–4 on the words [begin, end) of `C` from the sensors' words (fuse_bits_into's segment loop).
template <bool kHardware>
[[gnu::always_inline]] inline Counts fuse_words(const uint64_t* C, std::size_t begin, std::size_t end,
                                                const std::vector<const uint64_t*>& free_sets,
                                                const std::vector<std::array<const uint64_t*, 3>>& obstacle_sets,
                                                uint64_t* out_o, uint64_t* out_m, uint64_t* out_f) {
  Counts n;
  for (std::size_t w = begin; w < end; ++w) {
    const uint64_t c_w = C[w];
    if (c_w == 0) continue;  // nothing reachable here: the outputs stay empty
    // once: in some F_j; twice: in two or more. Some sensor other than i certifies a cell free exactly
    // when it is in twice, or in once and not in F_i.
    uint64_t once = 0, twice = 0;
    for (const uint64_t* F : free_sets) {
      twice |= once & F[w];
      once |= F[w];
    }
    uint64_t obstacle = 0, measured = 0;
    for (const auto& [P, O, F] : obstacle_sets) {
      if (O != nullptr) {
        const uint64_t others_free = F != nullptr ? (twice | (once & ~F[w])) : once;
        obstacle |= O[w] & ~others_free;
      }
      if (P != nullptr) measured |= P[w];
    }
    const uint64_t o = c_w & (obstacle | measured);
    const uint64_t m = c_w & measured;
    const uint64_t f = c_w & once & ~o;
    out_o[w] = o;
    out_m[w] = m;
    out_f[w] = f;
    n.reach += members<kHardware>(c_w);
    if (o != 0) n.obstacle += members<kHardware>(o);  // most words hold no obstacle
    if (m != 0) n.measured += members<kHardware>(m);
    if (f != 0) n.free += members<kHardware>(f);
  }
  return n;
}

CLOSERANGE_POPCNT_TARGET Counts fuse_words_popcnt(const uint64_t* C, std::size_t begin, std::size_t end,
                                                  const std::vector<const uint64_t*>& free_sets,
                                                  const std::vector<std::array<const uint64_t*, 3>>& obstacle_sets,
                                                  uint64_t* out_o, uint64_t* out_m, uint64_t* out_f) {
  return fuse_words<true>(C, begin, end, free_sets, obstacle_sets, out_o, out_m, out_f);
}

//! wide ∩ C word by word (restricted's loop).
template <bool kHardware>
[[gnu::always_inline]] inline Counts restrict_words(const uint64_t* C, const FusedBits& wide, FusedBits& out,
                                                    std::size_t words) {
  Counts n;
  const uint64_t *wo = wide.obstacle.words(), *wm = wide.measured.words(), *wf = wide.free.words();
  uint64_t *o_out = out.obstacle.words(), *m_out = out.measured.words(), *f_out = out.free.words();
  for (std::size_t w = 0; w < words; ++w) {
    const uint64_t c = C[w];
    if (c == 0) continue;
    const uint64_t o = wo[w] & c, m = wm[w] & c, f = wf[w] & c;
    o_out[w] = o;
    m_out[w] = m;
    f_out[w] = f;
    n.reach += members<kHardware>(c);
    if (o != 0) n.obstacle += members<kHardware>(o);  // most words hold no obstacle
    if (m != 0) n.measured += members<kHardware>(m);
    if (f != 0) n.free += members<kHardware>(f);
  }
  return n;
}

CLOSERANGE_POPCNT_TARGET Counts restrict_words_popcnt(const uint64_t* C, const FusedBits& wide, FusedBits& out,
                                                      std::size_t words) {
  return restrict_words<true>(C, wide, out, words);
}

}  // namespace

FusionResult fuse(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
                  const FusionConfig& config) {
  FusionResult result;
  fuse_into(lattice, reachable, sensors, config, result);
  return result;
}

void fuse_into(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
               const FusionConfig& config, FusionResult& result) {
  check_sizes(lattice, reachable, sensors);
  const std::size_t n = lattice.size();
  result.stale_sensors.clear();
  // Blocks small enough that the per-block accumulators stay in L1; every inner loop is a
  // branch-free byte loop the compiler vectorises.
  constexpr std::size_t kBlock = 1024;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  const bool reuse = result.obstacle.size() == n && result.measured.size() == n && result.free.size() == n &&
                     result.written_blocks.size() == blocks;
  if (!reuse) {
    result.obstacle.assign(n, 0);
    result.measured.assign(n, 0);
    result.free.assign(n, 0);
    result.written_blocks.assign(blocks, 0);
  }
  const Inputs in = select_inputs(sensors, config, result);

  alignas(64) std::array<uint8_t, kBlock> free_count, obstacle, measured;
  const uint8_t* C = reachable.data();
  uint8_t* out_obstacle = result.obstacle.data();
  uint8_t* out_measured = result.measured.data();
  uint8_t* out_free = result.free.data();
  std::size_t n_reach = 0, n_obstacle = 0, n_measured = 0, n_free = 0;

  for (std::size_t begin = 0; begin < n; begin += kBlock) {
    const std::size_t len = std::min(kBlock, n - begin);
    const uint8_t* c = C + begin;
    uint8_t any = 0;
    for (std::size_t k = 0; k < len; ++k) any |= c[k];
    uint8_t& written = result.written_blocks[begin / kBlock];
    if (any == 0) {  // nothing reachable here: the outputs are empty
      if (written) {
        std::fill_n(out_obstacle + begin, len, uint8_t{0});
        std::fill_n(out_measured + begin, len, uint8_t{0});
        std::fill_n(out_free + begin, len, uint8_t{0});
        written = 0;
      }
      continue;
    }
    written = 1;

    block_sets(in, begin, len, free_count.data(), obstacle.data(), measured.data());
    uint32_t s_reach = 0, s_obstacle = 0, s_measured = 0, s_free = 0;
    for (std::size_t k = 0; k < len; ++k) {
      const uint8_t in_c = c[k] != 0;
      const uint8_t o = static_cast<uint8_t>(in_c & (obstacle[k] | measured[k]));
      const uint8_t m = static_cast<uint8_t>(in_c & measured[k]);
      const uint8_t f = static_cast<uint8_t>(in_c & (free_count[k] != 0) & (o ^ 1));
      out_obstacle[begin + k] = o;
      out_measured[begin + k] = m;
      out_free[begin + k] = f;
      s_reach += in_c;
      s_obstacle += o;
      s_measured += m;
      s_free += f;
    }
    n_reach += s_reach;
    n_obstacle += s_obstacle;
    n_measured += s_measured;
    n_free += s_free;
  }
  set_counts(result, n_reach, n_obstacle, n_measured, n_free);
}

FusionResult restricted(const FusionResult& wide, const VoxelMask& reachable) {
  const std::size_t n = reachable.size();
  if (wide.obstacle.size() != n || wide.measured.size() != n || wide.free.size() != n) {
    throw std::invalid_argument("fuse: restricted: the fused sets have " + std::to_string(wide.obstacle.size()) +
                                " cells, C(t) has " + std::to_string(n));
  }
  FusionResult result;
  result.stale_sensors = wide.stale_sensors;
  result.obstacle.resize(n);
  result.measured.resize(n);
  result.free.resize(n);
  std::size_t n_reach = 0, n_obstacle = 0, n_measured = 0, n_free = 0;
  // Masks hold 0 or 1 (FusionResult; `reachable` is normalised first): a set within C is a byte AND.
  // One simple loop per mask, each of which the compiler vectorises; counts per block fit 32 bits.
  constexpr std::size_t kBlock = 1024;
  alignas(64) std::array<uint8_t, kBlock> c;
  auto narrow = [&](const uint8_t* __restrict in, uint8_t* __restrict out, std::size_t len) {
    uint32_t sum = 0;
    for (std::size_t k = 0; k < len; ++k) {
      out[k] = static_cast<uint8_t>(c[k] & in[k]);
      sum += out[k];
    }
    return sum;
  };
  for (std::size_t begin = 0; begin < n; begin += kBlock) {
    const std::size_t len = std::min(kBlock, n - begin);
    const uint8_t* __restrict C = reachable.data() + begin;
    uint32_t s_reach = 0;
    for (std::size_t k = 0; k < len; ++k) {
      c[k] = C[k] != 0;
      s_reach += c[k];
    }
    n_reach += s_reach;
    if (s_reach == 0) continue;  // nothing reachable: the outputs stay zero (C(t) is a fifth of the box or less)
    n_obstacle += narrow(wide.obstacle.data() + begin, result.obstacle.data() + begin, len);
    n_measured += narrow(wide.measured.data() + begin, result.measured.data() + begin, len);
    n_free += narrow(wide.free.data() + begin, result.free.data() + begin, len);
  }
  set_counts(result, n_reach, n_obstacle, n_measured, n_free);
  return result;
}

PackedFusion fuse_packed(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
                         const FusionConfig& config) {
  PackedFusion result;
  fuse_packed_into(lattice, reachable, sensors, config, result);
  return result;
}

void fuse_packed_into(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
                      const FusionConfig& config, PackedFusion& result) {
  check_sizes(lattice, reachable, sensors);
  const std::size_t n = lattice.size();
  FusionResult names;  // select_inputs reports the stale sensors into a result
  const Inputs in = select_inputs(sensors, config, names);
  result.stale_sensors = std::move(names.stale_sensors);
  result.code.assign(n, 0);  // a buffer of this size is kept: cleared in place, no new pages
  constexpr std::size_t kBlock = 1024;
  alignas(64) std::array<uint8_t, kBlock> free_count, obstacle, measured;
  const uint8_t* C = reachable.data();
  for (std::size_t begin = 0; begin < n; begin += kBlock) {
    const std::size_t len = std::min(kBlock, n - begin);
    const uint8_t* c = C + begin;
    uint8_t any = 0;
    for (std::size_t k = 0; k < len; ++k) any |= c[k];
    if (any == 0) continue;  // nothing reachable here: the codes stay 0
    block_sets(in, begin, len, free_count.data(), obstacle.data(), measured.data());
    uint8_t* out = result.code.data() + begin;
    for (std::size_t k = 0; k < len; ++k) {
      const uint8_t in_c = c[k] != 0;
      const uint8_t o = static_cast<uint8_t>(in_c & (obstacle[k] | measured[k]));
      const uint8_t m = static_cast<uint8_t>(in_c & measured[k]);
      const uint8_t f = static_cast<uint8_t>(in_c & (free_count[k] != 0) & (o ^ 1));
      out[k] = static_cast<uint8_t>(o | (m << 1) | (f << 2));
    }
  }
}

FusionResult restricted(const Lattice& lattice, const PackedFusion& wide, const VoxelMask& reachable,
                        const CellWindow& within) {
  const std::size_t n = reachable.size();
  if (n != lattice.size() || wide.code.size() != n) {
    throw std::invalid_argument("fuse: restricted: the fused sets have " + std::to_string(wide.code.size()) +
                                " cells, C(t) " + std::to_string(n) + ", the lattice " +
                                std::to_string(lattice.size()));
  }
  const CellWindow w = within.intersect(CellWindow::all(lattice));
  if (!within.empty() && (w.lo != within.lo || w.hi != within.hi))
    throw std::invalid_argument("fuse: restricted: the window is not inside the lattice");
  FusionResult result;
  result.stale_sensors = wide.stale_sensors;
  result.obstacle.resize(n);
  result.measured.resize(n);
  result.free.resize(n);
  std::size_t n_reach = 0, n_measured = 0, n_free = 0;
  const Vec3i d = lattice.dims();
  const auto len = w.empty() ? std::size_t{0} : static_cast<std::size_t>(w.hi.x() - w.lo.x());
  std::vector<uint8_t> code(len);
  for (int z = w.lo.z(); z < w.hi.z() && len > 0; ++z) {
    for (int y = w.lo.y(); y < w.hi.y(); ++y) {
      const std::size_t begin = (static_cast<std::size_t>(z) * d.y() + y) * d.x() + w.lo.x();
      const uint8_t* __restrict C = reachable.data() + begin;
      const uint8_t* __restrict wide_code = wide.code.data() + begin;
      uint32_t s_reach = 0;
      uint8_t any = 0;
      for (std::size_t k = 0; k < len; ++k) {
        const uint8_t c = C[k] != 0;
        s_reach += c;
        code[k] = static_cast<uint8_t>(wide_code[k] & (0 - c));  // the codes within C
        any |= code[k];
      }
      n_reach += s_reach;
      if (any == 0) continue;  // nothing of O, M, F in C here: the outputs stay zero
      uint8_t* __restrict o_out = result.obstacle.data() + begin;
      uint8_t* __restrict m_out = result.measured.data() + begin;
      uint8_t* __restrict f_out = result.free.data() + begin;
      uint32_t s_obstacle = 0, s_measured = 0, s_free = 0;
      for (std::size_t k = 0; k < len; ++k) {
        o_out[k] = static_cast<uint8_t>(code[k] & PackedFusion::kObstacle);
        m_out[k] = static_cast<uint8_t>((code[k] >> 1) & 1);
        f_out[k] = static_cast<uint8_t>((code[k] >> 2) & 1);
        s_obstacle += o_out[k];
        s_measured += m_out[k];
        s_free += f_out[k];
      }
      n_measured += s_measured;
      n_free += s_free;
      if (s_obstacle == 0) continue;
      for (std::size_t k = 0; k < len; ++k)
        if (o_out[k]) result.obstacle_cells.push_back(static_cast<uint32_t>(begin + k));
    }
  }
  set_counts(result, n_reach, result.obstacle_cells.size(), n_measured, n_free);
  return result;
}

void fuse_bits_into(const CellBits& reachable, const std::vector<SensorBitsView>& sensors, const FusionConfig& config,
                    FusedBits& result) {
  const std::size_t n = reachable.size();
  if (sensors.size() > 255)
    throw std::invalid_argument("fuse: at most 255 sensors (got " + std::to_string(sensors.size()) + ")");
  for (const SensorBitsView& s : sensors) {
    const std::pair<const char*, const CellBits*> sets[] = {{"P", s.P}, {"O", s.O}, {"F", s.F}};
    for (const auto& [set_name, bits] : sets) {
      if (bits != nullptr && bits->size() != n) {
        throw std::invalid_argument("fuse: sensor '" + s.name + "' set " + set_name + " has " +
                                    std::to_string(bits->size()) + " cells, C(t) " + std::to_string(n));
      }
    }
  }
  // The inputs as in select_inputs: F of every sensor that certifies free space, {P, O, F} of every sensor
  // whose obstacles count (its own F, to tell "some other sensor certifies it free"); each with its words.
  result.stale_sensors.clear();
  struct Input {
    const uint64_t *P, *O, *F;
    bool frees, obstacles;
    std::size_t begin, end;  // its members' words
  };
  const std::size_t words = reachable.word_count();
  std::vector<Input> inputs;
  std::vector<std::size_t> cuts = {0, words};
  for (const SensorBitsView& s : sensors) {
    if (s.stale) result.stale_sensors.push_back(s.name);
    const bool keep_obstacles = !s.stale || config.stale == StalePolicy::keep_obstacles;
    const uint64_t* F = (!s.stale && s.F != nullptr) ? s.F->words() : nullptr;
    Input in{s.P ? s.P->words() : nullptr,
             s.O ? s.O->words() : nullptr,
             F,
             F != nullptr,
             keep_obstacles && (s.P != nullptr || s.O != nullptr),
             std::min(s.words_begin, words),
             std::min(s.words_end, words)};
    if (!in.frees && !in.obstacles) continue;
    if (in.begin >= in.end) continue;  // no member anywhere
    inputs.push_back(in);
    cuts.push_back(in.begin);
    cuts.push_back(in.end);
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  result.obstacle.assign(n);
  result.measured.assign(n);
  result.free.assign(n);
  const uint64_t* C = reachable.words();
  uint64_t* out_o = result.obstacle.words();
  uint64_t* out_m = result.measured.words();
  uint64_t* out_f = result.free.words();
  std::vector<const uint64_t*> free_sets;
  std::vector<std::array<const uint64_t*, 3>> obstacle_sets;
  const bool hardware = has_popcnt();
  Counts n_all;
  // Between two consecutive cuts the same sensors may have members: only their words are read there.
  for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
    const std::size_t seg_begin = cuts[c], seg_end = cuts[c + 1];
    free_sets.clear();
    obstacle_sets.clear();
    for (const Input& in : inputs) {
      if (in.begin > seg_begin || in.end < seg_end) continue;  // no member of it here
      if (in.frees) free_sets.push_back(in.F);
      if (in.obstacles) obstacle_sets.push_back({in.P, in.O, in.F});
    }
    n_all += hardware ? fuse_words_popcnt(C, seg_begin, seg_end, free_sets, obstacle_sets, out_o, out_m, out_f)
                      : fuse_words<false>(C, seg_begin, seg_end, free_sets, obstacle_sets, out_o, out_m, out_f);
  }
  set_counts(result, n_all.reach, n_all.obstacle, n_all.measured, n_all.free);
}

FusedBits fuse_bits(const CellBits& reachable, const std::vector<SensorBitsView>& sensors, const FusionConfig& config) {
  FusedBits result;
  fuse_bits_into(reachable, sensors, config, result);
  return result;
}

FusedBits restricted(const FusedBits& wide, const CellBits& reachable) {
  const std::size_t n = reachable.size();
  if (wide.obstacle.size() != n || wide.measured.size() != n || wide.free.size() != n) {
    throw std::invalid_argument("fuse: restricted: the fused sets have " + std::to_string(wide.obstacle.size()) +
                                " cells, C(t) has " + std::to_string(n));
  }
  FusedBits result;
  result.stale_sensors = wide.stale_sensors;
  result.obstacle.assign(n);
  result.measured.assign(n);
  result.free.assign(n);
  const Counts counts = has_popcnt() ? restrict_words_popcnt(reachable.words(), wide, result, reachable.word_count())
                                     : restrict_words<false>(reachable.words(), wide, result, reachable.word_count());
  set_counts(result, counts.reach, counts.obstacle, counts.measured, counts.free);
  return result;
}

FusionResult fuse_reference(const Lattice& lattice, const VoxelMask& reachable,
                            const std::vector<SensorSetsView>& sensors, const FusionConfig& config) {
  check_sizes(lattice, reachable, sensors);
  const std::size_t n = lattice.size();
  FusionResult result;
  result.obstacle.assign(n, 0);
  result.measured.assign(n, 0);
  result.free.assign(n, 0);
  auto member = [](const VoxelMask* mask, std::size_t v) { return mask != nullptr && (*mask)[v] != 0; };
  for (const SensorSetsView& s : sensors) {
    if (s.stale) result.stale_sensors.push_back(s.name);
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (reachable[v] == 0) continue;
    ++result.reachable_voxels;
    bool in_o = false, in_m = false, in_f = false;
    for (std::size_t i = 0; i < sensors.size(); ++i) {
      const SensorSetsView& s = sensors[i];
      if (!s.stale) in_f = in_f || member(s.F, v);
      if (s.stale && config.stale == StalePolicy::unknown) continue;
      bool freed_by_other = false;
      for (std::size_t j = 0; j < sensors.size(); ++j) {
        if (j != i && !sensors[j].stale && member(sensors[j].F, v)) freed_by_other = true;
      }
      const bool o_tilde = member(s.O, v) && !freed_by_other;
      in_o = in_o || member(s.P, v) || o_tilde;
      in_m = in_m || member(s.P, v);
    }
    result.obstacle[v] = in_o;
    result.measured[v] = in_m;
    result.free[v] = in_f && !in_o;
    result.obstacle_voxels += in_o;
    result.measured_voxels += in_m;
    result.free_voxels += in_f && !in_o;
  }
  result.occluded_voxels = result.obstacle_voxels - result.measured_voxels;
  result.unknown_voxels = result.reachable_voxels - result.obstacle_voxels - result.free_voxels;
  return result;
}

}  // namespace closerange::fuse

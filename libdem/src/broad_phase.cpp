// SPDX-License-Identifier: BSD-3-Clause
// Broad phase: Verlet lists of member-sphere pairs from a cell list.
//
// Cells are sized for the median sphere (2 r + skin). Each pair is owned by its larger sphere (ties: the
// lower index), and an owner searches as many cell rings as its own reach (2 r_i + skin) needs, so a
// 1:10 size ratio costs wider searches only for the few large spheres. Pairs inside one clump are never
// listed. The list order is canonical (owner, then partner index), which makes force sums independent of
// when rebuilds happen and of the thread count. Contact history moves from the old list to the new one.
#include <omp.h>

#include <algorithm>
#include <cmath>

#include "wall_geometry.hpp"
#include "world_impl.hpp"

namespace clumpkit::dem {
namespace {

/// A cursor into a saved list (sorted by owner) for owners taken in ascending order.
struct SavedCursor {
  const std::vector<int>& owners;
  const std::vector<int>& partners;
  size_t k;
  SavedCursor(const std::vector<int>& o, const std::vector<int>& p, int first_owner)
      : owners(o),
        partners(p),
        k(static_cast<size_t>(std::lower_bound(o.begin(), o.end(), first_owner) - o.begin())) {}
  /// Appends the partners that `owner` (not below the last one asked for) has to out.
  void append(int owner, std::vector<int>& out) {
    while (k < owners.size() && owners[k] < owner) ++k;
    for (; k < owners.size() && owners[k] == owner; ++k) out.push_back(partners[k]);
  }
};

/// Sorts out[begin, end) and drops repeats.
inline void sortUnique(std::vector<int>& out, size_t begin) {
  const auto first = out.begin() + static_cast<std::ptrdiff_t>(begin);
  std::sort(first, out.end());
  out.erase(std::unique(first, out.end()), out.end());
}

inline int cellCoord(double x, double lo, double h, int n) {
  double f = (x - lo) / h;
  if (!(f >= 0.0)) f = 0.0;  // also NaN
  if (f > n - 1) f = n - 1;
  return static_cast<int>(f);
}

}  // namespace

// The automatic skin. A thick skin lists pairs that are not touching, and each costs work at every step
// (distance test, zero record, force sums); a thin one makes motion trigger rebuilds sooner. For small
// skins the idle pairs grow about linearly with the skin s and the steps between rebuilds too, so the cost
// per step is a s + b / s, least where both terms are equal: s' = s sqrt(b / a). Both terms are taken from
// counts (pairs listed, pairs in force, steps since the last rebuild), not timings, so the same run
// rebuilds at the same steps on any machine. The lists never miss a contact whatever the skin, and the
// force sums add pairs in canonical order with zero records for idle pairs, so the skin changes the work
// and not a bit of the trajectory. Costs are in units of one idle pair for one step, measured on the
// dense bed of tests/bench/bench_dem.cpp: about 7 ns per idle pair-step; a rebuild about 450 ns per sphere
// plus 200 ns per listed pair (a sparse scene rebuilds for a third of that, and its skin goes to the
// ceiling all the same).
double World::Impl::rebuildCost() const {
  constexpr double kPerSphere = 64.0, kPerPair = 29.0;
  return kPerSphere * numSpheres() + kPerPair * static_cast<double>(pair_i.size() + wpair_s.size());
}

double World::Impl::idlePairs() const {
  const double listed = static_cast<double>(pair_i.size() + wpair_s.size());
  // Bonds include touching pairs, so with mastic the larger count is the closer to the pairs in force.
  const double in_use =
      any_mastic ? std::max(last_stats.contacts, last_stats.mastic_bonds) : last_stats.contacts;
  return std::max(listed - in_use, 0.0);
}

void World::Impl::adaptSkin() {
  const auto steps = static_cast<double>(step - last_rebuild_step);
  if (!(steps >= 1.0) || !(min_radius > 0.0)) return;
  const double idle = std::max(idlePairs(), 1.0);
  const double factor = std::clamp(std::sqrt(rebuildCost() / steps / idle), 0.5, 2.0);
  skin = std::clamp(skin * factor, kAutoSkinMin * min_radius, kAutoSkinMax * min_radius);
}

// A bed at rest never moves past its skin, so its idle pairs would be paid for ever: once they have cost
// four rebuilds since the last one, a rebuild (which halves the skin, adaptSkin) pays for itself.
bool World::Impl::skinShrinkPays() const {
  if (!auto_skin || dirty || !(skin > kAutoSkinMin * min_radius * (1.0 + 1e-12))) return false;
  return static_cast<double>(step - last_rebuild_step) * idlePairs() > 4.0 * rebuildCost();
}

// Who works on which units changes the locality of the work, never the results (per-unit records and
// totals). Units taken in index order give each thread one block of memory; units sorted along the scene
// interleave the threads' memory, which costs where the blocks meet (measured: falling clumps 20 % slower
// on 2 threads), but they confine a thread to one slab, which pays when index order puts touching
// clumps on different threads (a bed numbered layer by layer as it was poured: 1.6x faster at 4,000
// clumps). So the sorted order is taken only where it halves the listed pairs that cross threads.
void World::Impl::chooseUnitOrder() {
  const int nu = numUnits();
  std::vector<int> along = unitsAlongWidestAxis();
  // Thread of the unit at position p of a take order, for an even split.
  auto threadAt = [&](int p) { return static_cast<int>(static_cast<long long>(p) * threads / nu); };
  std::vector<int> thread_in_order(static_cast<size_t>(nu));
  for (int p = 0; p < nu; ++p)
    thread_in_order[static_cast<size_t>(along[static_cast<size_t>(p)])] = threadAt(p);
  long long cross_index = 0, cross_sorted = 0;
  for (size_t p = 0; p < pair_i.size(); ++p) {
    const int ua = sph_clump[pair_i[p]] / kClumpUnit, ub = sph_clump[pair_j[p]] / kClumpUnit;
    cross_index += threadAt(ua) != threadAt(ub);
    cross_sorted += thread_in_order[static_cast<size_t>(ua)] != thread_in_order[static_cast<size_t>(ub)];
  }
  // Slabs are taken when they halve the crossing pairs and kept until index order is the better one
  // again, so that a scene near the threshold does not swap its threads' memory at every rebuild.
  const bool sorted = split.ordered() ? cross_sorted <= cross_index : 2 * cross_sorted < cross_index;
  if (sorted) {
    split.setOrder(std::move(along));
    ++times.sorted_splits;
  } else {
    split.setOrder({});
  }
}

std::vector<int> World::Impl::unitsAlongWidestAxis() const {
  const int nu = numUnits();
  std::vector<Vec3> centre(static_cast<size_t>(nu), Vec3::Zero());
  Vec3 sum = Vec3::Zero(), sum2 = Vec3::Zero();
  for (int u = 0; u < nu; ++u) {
    Vec3 c = Vec3::Zero();
    for (int k = unitFirstClump(u); k < unitFirstClump(u + 1); ++k) c += pos[k];
    c /= static_cast<double>(unitFirstClump(u + 1) - unitFirstClump(u));
    if (!std::isfinite(c.sum())) c.setZero();  // the run stops on it; the sort needs an order
    centre[static_cast<size_t>(u)] = c;
    sum += c;
    sum2 += c.cwiseProduct(c);
  }
  int axis = 0;
  (sum2 - sum.cwiseProduct(sum) / std::max(nu, 1)).maxCoeff(&axis);
  std::vector<int> order(static_cast<size_t>(nu));
  for (int u = 0; u < nu; ++u) order[static_cast<size_t>(u)] = u;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return centre[static_cast<size_t>(a)](axis) < centre[static_cast<size_t>(b)](axis);
  });
  return order;
}

void World::Impl::saveActiveContacts() {
  old_i.clear();
  old_j.clear();
  old_shear.clear();
  old_roll.clear();
  for (size_t p = 0; p < pair_i.size(); ++p) {
    if (!pair_active[p]) continue;
    old_i.push_back(pair_i[p]);
    old_j.push_back(pair_j[p]);
    if (any_friction) old_shear.push_back(pair_shear[p]);
    if (any_rolling) old_roll.push_back(pair_roll[p]);
  }
  old_ws.clear();
  old_ww.clear();
  old_wshear.clear();
  old_wroll.clear();
  for (size_t p = 0; p < wpair_s.size(); ++p) {
    if (!wpair_active[p]) continue;
    old_ws.push_back(wpair_s[p]);
    old_ww.push_back(wpair_w[p]);
    if (any_friction) old_wshear.push_back(wpair_shear[p]);
    if (any_rolling) old_wroll.push_back(wpair_roll[p]);
  }
  old_bi.clear();
  old_bj.clear();
  old_bstate.clear();
  if (any_mastic)
    for (size_t p = 0; p < pair_live.size(); ++p) {
      if (!pair_live[p]) continue;
      old_bi.push_back(pair_i[p]);
      old_bj.push_back(pair_j[p]);
      old_bstate.push_back(pair_mastic[p]);
    }
}

void World::Impl::rebuildNeighbours() {
  const int ns = numSpheres();
  const int nc = numClumps();
  if (!dirty || !pair_i.empty() || !wpair_s.empty()) saveActiveContacts();
  // A forced rebuild (clumps added or moved by hand, a restart) says nothing about how fast they move.
  if (auto_skin && !dirty) adaptSkin();
  last_rebuild_step = step;
  dirty = false;

  // Bounds of the finite sphere positions.
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (int s = 0; s < ns; ++s) {
    const Vec3& x = sph_pos[s];
    if (!std::isfinite(x.sum())) continue;
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  if (!(lo.x() <= hi.x())) lo = hi = Vec3::Zero();
  box_lo = lo;
  box_hi = hi;

  if (cell_radius <= 0.0 && ns > 0) {
    std::vector<double> r(sph_rad.begin(), sph_rad.end());
    std::nth_element(r.begin(), r.begin() + ns / 2, r.end());
    cell_radius = std::max(r[static_cast<size_t>(ns / 2)], max_radius / 6.0);
    if (max_radius <= 1.5 * cell_radius) cell_radius = max_radius;
  }
  // Mastic bonds reach across a gap, so pairs are listed that much further apart (pad = skin without).
  const double pad = skin + mastic_range;
  double h = std::max(2.0 * cell_radius + pad, 1e-300);
  const Vec3 ext = hi - lo;
  int nx, ny, nz;
  // The cap only guards memory against a few far-flung spheres; it must not coarsen the grid of a tall,
  // mostly empty column (a poured specimen), where coarse cells hold dozens of spheres each.
  const double max_cells = 32.0 * ns + 4096.0;  // at most 128 bytes of cell starts per sphere
  for (;;) {
    const double fx = std::floor(ext.x() / h) + 1, fy = std::floor(ext.y() / h) + 1,
                 fz = std::floor(ext.z() / h) + 1;
    if (fx * fy * fz <= max_cells) {
      nx = static_cast<int>(fx);
      ny = static_cast<int>(fy);
      nz = static_cast<int>(fz);
      break;
    }
    h *= 1.25;
  }
  const int ncell = nx * ny * nz;

  // Counting sort of the spheres into cells (ascending index inside a cell).
  assignTight(cell_start, static_cast<size_t>(ncell) + 1, 0);
  sphere_cell.resize(static_cast<size_t>(ns));
  for (int s = 0; s < ns; ++s) {
    const Vec3& x = sph_pos[s];
    const int c = (cellCoord(x.z(), lo.z(), h, nz) * ny + cellCoord(x.y(), lo.y(), h, ny)) * nx +
                  cellCoord(x.x(), lo.x(), h, nx);
    sphere_cell[s] = c;
    ++cell_start[static_cast<size_t>(c) + 1];
  }
  for (int c = 0; c < ncell; ++c) cell_start[c + 1] += cell_start[c];
  cell_items.resize(static_cast<size_t>(ns));
  {
    std::vector<int> cursor(cell_start.begin(), cell_start.end() - 1);
    for (int s = 0; s < ns; ++s) cell_items[static_cast<size_t>(cursor[sphere_cell[s]]++)] = s;
  }

  // Owned neighbours of each sphere, then walls, in chunks of consecutive spheres whose buffers are joined
  // in order. With threads, many more chunks than threads, taken as each thread gets free: the spheres
  // at the bottom of a pour have more neighbours and walls than those above, and two equal halves by
  // index left one thread waiting (a scan that gained 1.68x from a second thread, RESULTS.md).
  owner_start.assign(static_cast<size_t>(ns) + 1, 0);
  wall_start.assign(static_cast<size_t>(ns) + 1, 0);
  const int nw = static_cast<int>(walls.size());
  const int nthreads = std::max(1, threads);
  const int nchunks = nthreads > 1 ? std::max(1, std::min(ns / 64, 16 * nthreads)) : 1;
  chunk_pairs.resize(static_cast<size_t>(nchunks));
  chunk_wpairs.resize(static_cast<size_t>(nchunks));
  auto scan = [&](int chunk) {
    auto& out = chunk_pairs[static_cast<size_t>(chunk)];
    auto& wout = chunk_wpairs[static_cast<size_t>(chunk)];
    out.clear();
    wout.clear();
    const int s0 = static_cast<int>(static_cast<long long>(ns) * chunk / nchunks);
    const int s1 = static_cast<int>(static_cast<long long>(ns) * (chunk + 1) / nchunks);
    SavedCursor saved(old_i, old_j, s0), saved_bonds(old_bi, old_bj, s0), saved_walls(old_ws, old_ww, s0);
    for (int i = s0; i < s1; ++i) {
      const Vec3 xi = sph_pos[i];
      const double ri = sph_rad[i];
      const int ci = sph_clump[i];
      const int cell = sphere_cell[i];
      const int cx = cell % nx, cy = (cell / nx) % ny, cz = cell / (nx * ny);
      const int reach = std::max(1, static_cast<int>(std::ceil((2.0 * ri + pad) / h)));
      const size_t begin = out.size();
      for (int z = std::max(0, cz - reach); z <= std::min(nz - 1, cz + reach); ++z)
        for (int y = std::max(0, cy - reach); y <= std::min(ny - 1, cy + reach); ++y) {
          const int row = (z * ny + y) * nx;
          const int c0 = cell_start[row + std::max(0, cx - reach)];
          const int c1 = cell_start[row + std::min(nx - 1, cx + reach) + 1];
          for (int k = c0; k < c1; ++k) {
            const int j = cell_items[k];
            if (sph_clump[j] == ci || !ownsPair(i, j, sph_rad)) continue;
            const double cut = ri + sph_rad[j] + pad;
            if ((sph_pos[j] - xi).squaredNorm() < cut * cut) out.push_back(j);
          }
        }
      // Pairs in force at the last evaluation stay listed even when they moved apart past the skin in one
      // step, so that the narrow phase ends them as usual (a spring's released energy, a bond's loss) and
      // in pair order: the energy totals too are then the same with any skin.
      saved.append(i, out);
      if (any_mastic) saved_bonds.append(i, out);
      sortUnique(out, begin);
      owner_start[static_cast<size_t>(i) + 1] = static_cast<int>(out.size() - begin);
      const size_t wbegin = wout.size();
      for (int w = 0; w < nw; ++w) {
        double gap;
        Vec3 u;
        wallGap(walls[static_cast<size_t>(w)], xi, gap, u);
        if (gap < ri + skin) wout.push_back(w);
      }
      if (!old_ws.empty()) {
        saved_walls.append(i, wout);
        sortUnique(wout, wbegin);
      }
      wall_start[static_cast<size_t>(i) + 1] = static_cast<int>(wout.size() - wbegin);
    }
  };
  if (nchunks <= 1) {
    scan(0);
  } else {
#pragma omp parallel for num_threads(nthreads) schedule(dynamic, 1)
    for (int c = 0; c < nchunks; ++c) scan(c);
  }
  for (int s = 0; s < ns; ++s) {
    owner_start[s + 1] += owner_start[s];
    wall_start[s + 1] += wall_start[s];
  }
  const int np = owner_start[ns];
  const int nwp = wall_start[ns];
  resizeTight(pair_i, static_cast<size_t>(np));
  resizeTight(pair_j, static_cast<size_t>(np));
  resizeTight(wpair_s, static_cast<size_t>(nwp));
  resizeTight(wpair_w, static_cast<size_t>(nwp));
  {
    size_t at = 0, wat = 0;
    for (int c = 0; c < nchunks; ++c) {
      const auto& in = chunk_pairs[static_cast<size_t>(c)];
      std::copy(in.begin(), in.end(), pair_j.begin() + static_cast<std::ptrdiff_t>(at));
      at += in.size();
      const auto& win = chunk_wpairs[static_cast<size_t>(c)];
      std::copy(win.begin(), win.end(), wpair_w.begin() + static_cast<std::ptrdiff_t>(wat));
      wat += win.size();
      // Kept for the next rebuild, without the spare half that push_back's doubling may leave.
      resizeTight(chunk_pairs[static_cast<size_t>(c)], in.size());
      resizeTight(chunk_wpairs[static_cast<size_t>(c)], win.size());
    }
  }
  for (int s = 0; s < ns; ++s) {
    for (int p = owner_start[s]; p < owner_start[s + 1]; ++p) pair_i[p] = s;
    for (int p = wall_start[s]; p < wall_start[s + 1]; ++p) wpair_s[p] = s;
  }

  // Carry the history of contacts that were active.
  assignTight(pair_active, static_cast<size_t>(np), 0);
  assignTight(wpair_active, static_cast<size_t>(nwp), 0);
  // No pair holds a force until it is evaluated; the force sums rely on zero records (reduceClump).
  assignTight(pair_force, static_cast<size_t>(np), PairForce{Vec3::Zero(), Vec3::Zero()});
  assignTight(wpair_force, static_cast<size_t>(nwp), WallForce{Vec3::Zero(), 0.0});
  resizeTight(wpair_wall_vel, static_cast<size_t>(nwp));
  if (any_friction) {
    assignTight(pair_shear, static_cast<size_t>(np), Vec3::Zero());
    assignTight(wpair_shear, static_cast<size_t>(nwp), Vec3::Zero());
  }
  if (any_rolling) {
    assignTight(pair_roll, static_cast<size_t>(np), Vec3::Zero());
    assignTight(wpair_roll, static_cast<size_t>(nwp), Vec3::Zero());
  }
  if (any_mastic) {
    assignTight(pair_mastic, static_cast<size_t>(np), MasticState{});
    assignTight(pair_live, static_cast<size_t>(np), 0);
  }
  const int nold = static_cast<int>(old_i.size());
  const int nbold = static_cast<int>(old_bi.size());
  const int nwold = static_cast<int>(old_ws.size());
  parallelFor(ns, threads, [&](int s) {
    if (owner_start[s] < owner_start[s + 1] && nold > 0) {
      int k = static_cast<int>(std::lower_bound(old_i.begin(), old_i.end(), s) - old_i.begin());
      for (int p = owner_start[s]; p < owner_start[s + 1] && k < nold && old_i[k] == s; ++p) {
        while (k < nold && old_i[k] == s && old_j[k] < pair_j[p]) ++k;
        if (k < nold && old_i[k] == s && old_j[k] == pair_j[p]) {
          pair_active[p] = 1;
          if (any_friction) pair_shear[p] = old_shear[k];
          if (any_rolling) pair_roll[p] = old_roll[k];
          ++k;
        }
      }
    }
    if (any_mastic && owner_start[s] < owner_start[s + 1] && nbold > 0) {
      int k = static_cast<int>(std::lower_bound(old_bi.begin(), old_bi.end(), s) - old_bi.begin());
      for (int p = owner_start[s]; p < owner_start[s + 1] && k < nbold && old_bi[k] == s; ++p) {
        while (k < nbold && old_bi[k] == s && old_bj[k] < pair_j[p]) ++k;
        if (k < nbold && old_bi[k] == s && old_bj[k] == pair_j[p]) {
          pair_live[p] = 1;
          pair_mastic[p] = old_bstate[k];
          ++k;
        }
      }
    }
    if (wall_start[s] < wall_start[s + 1] && nwold > 0) {
      int k = static_cast<int>(std::lower_bound(old_ws.begin(), old_ws.end(), s) - old_ws.begin());
      for (int p = wall_start[s]; p < wall_start[s + 1] && k < nwold && old_ws[k] == s; ++p) {
        while (k < nwold && old_ws[k] == s && old_ww[k] < wpair_w[p]) ++k;
        if (k < nwold && old_ws[k] == s && old_ww[k] == wpair_w[p]) {
          wpair_active[p] = 1;
          if (any_friction) wpair_shear[p] = old_wshear[k];
          if (any_rolling) wpair_roll[p] = old_wroll[k];
          ++k;
        }
      }
    }
  });
  // The carried history lives on in the new list; the old one is scratch until the next rebuild.
  for (auto* v : {&old_i, &old_j, &old_ws, &old_ww, &old_bi, &old_bj}) freeMemory(*v);
  for (auto* v : {&old_shear, &old_roll, &old_wshear, &old_wroll}) freeMemory(*v);
  freeMemory(old_bstate);

  // Per clump, the pairs where one of its spheres is the partner, in pair order: with the pairs its spheres
  // own (contiguous), the fixed order of the force sums.
  assignTight(adj_start, static_cast<size_t>(nc) + 1, 0);
  for (int p = 0; p < np; ++p) ++adj_start[static_cast<size_t>(sph_clump[pair_j[p]]) + 1];
  for (int c = 0; c < nc; ++c) adj_start[c + 1] += adj_start[c];
  resizeTight(adj, static_cast<size_t>(adj_start[nc]));
  adj_cursor.assign(adj_start.begin(), adj_start.end() - 1);
  for (int p = 0; p < np; ++p) adj[static_cast<size_t>(adj_cursor[sph_clump[pair_j[p]]]++)] = p;
  if (any_film) assignTight(film_pairs, static_cast<size_t>(nc), 0);  // counted at every step

  resizeTight(ref_orient, static_cast<size_t>(nc));
  for (int c = 0; c < nc; ++c) {
    ref_pos[c] = pos[c];
    ref_angle[c] = 0.0;
    ref_orient[c] = orient[c];
  }
  if (threads > 1) chooseUnitOrder();
  wall_ref = walls;
  clumps_past_skin = -1;  // counted against the old reference poses
}

}  // namespace clumpkit::dem

// SPDX-License-Identifier: BSD-3-Clause
// Binary checkpoint: the dynamic state (clumps, walls, active contacts with their springs, energy
// accumulators). Doubles are stored bit for bit, so a restart continues exactly like the uninterrupted
// run: the neighbour list is rebuilt on load, and its canonical order makes the force sums the same.
#include <cstring>
#include <istream>
#include <ostream>

#include "world_impl.hpp"

namespace clumpkit::dem {
namespace {

// Version 2 adds the storage order of the clumps (clump_order.cpp); version 1 files load in id order.
// Version 3 adds each wall's radial velocity (a servo cylinder); older files had no such wall and load with
// 0. Version 4 adds each wall's motion kind, which the world that loads the file must give it too: a
// prescribed pose is a function the file cannot hold, and a world that forgot it would hold the wall still.
constexpr char kMagic[8] = {'C', 'K', 'D', 'E', 'M', 'C', 'P', '4'};
constexpr char kMagicV3[8] = {'C', 'K', 'D', 'E', 'M', 'C', 'P', '3'};
constexpr char kMagicV2[8] = {'C', 'K', 'D', 'E', 'M', 'C', 'P', '2'};
constexpr char kMagicV1[8] = {'C', 'K', 'D', 'E', 'M', 'C', 'P', '1'};
constexpr char kEnd[8] = {'C', 'K', 'D', 'E', 'M', 'E', 'N', 'D'};

template <class T>
void put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
void putVec(std::ostream& out, const Vec3& v) {
  for (int k = 0; k < 3; ++k) put(out, v(k));
}

struct Reader {
  std::istream& in;
  template <class T>
  T get() {
    T v{};
    in.read(reinterpret_cast<char*>(&v), sizeof(T));
    if (!in) throw Error("checkpoint: truncated or unreadable");
    return v;
  }
  Vec3 vec() {
    Vec3 v;
    for (int k = 0; k < 3; ++k) v(k) = get<double>();
    return v;
  }
};

}  // namespace

void World::saveCheckpoint(std::ostream& out) const {
  if (!impl_->prepared) const_cast<Impl&>(*impl_).prepare();
  const auto& m = *impl_;
  out.write(kMagic, sizeof(kMagic));
  put<std::int64_t>(out, m.numClumps());
  put<std::int64_t>(out, m.numSpheres());
  put<std::int64_t>(out, static_cast<std::int64_t>(m.walls.size()));
  put<std::int64_t>(out, static_cast<std::int64_t>(m.materials.size()));
  put<std::int64_t>(out, static_cast<std::int64_t>(m.shapes.size()));
  for (int c = 0; c < m.numClumps(); ++c) put<std::int32_t>(out, m.idOf(c));
  // A sort asked for (sortClumps) and not yet made: the restarted run makes it at its next step too.
  put<std::uint8_t>(out, m.sort_pending ? 1 : 0);
  put(out, m.dt);
  put<std::int64_t>(out, m.step);
  put(out, m.dissipated_damping);
  put(out, m.dissipated_friction);
  for (int c = 0; c < m.numClumps(); ++c) {
    putVec(out, m.pos[c]);
    const Quat& q = m.orient[c];
    put(out, q.w());
    put(out, q.x());
    put(out, q.y());
    put(out, q.z());
    putVec(out, m.vel[c]);
    putVec(out, m.ang_mom[c]);
    putVec(out, m.force[c]);
    putVec(out, m.torque[c]);
  }
  for (size_t w = 0; w < m.walls.size(); ++w) {
    const WallState& s = m.walls[w];
    putVec(out, s.point);
    putVec(out, s.normal);
    putVec(out, s.velocity);
    putVec(out, s.angular_velocity);
    putVec(out, s.force);
    put(out, s.work);
    put(out, s.def.radius);
    put(out, s.def.servo_target_force);
    put(out, s.radial_velocity);
    put<std::uint8_t>(out, static_cast<std::uint8_t>(s.def.motion));
    put<std::int64_t>(out, m.wall_contacts[w]);
    put(out, m.wall_kn[w]);
  }
  std::int64_t nactive = 0;
  for (auto a : m.pair_active) nactive += a;
  put(out, nactive);
  for (size_t p = 0; p < m.pair_i.size(); ++p) {
    if (!m.pair_active[p]) continue;
    put<std::int32_t>(out, m.pair_i[p]);
    put<std::int32_t>(out, m.pair_j[p]);
    putVec(out, m.any_friction ? m.pair_shear[p] : Vec3::Zero());
    putVec(out, m.any_rolling ? m.pair_roll[p] : Vec3::Zero());
  }
  std::int64_t nwactive = 0;
  for (auto a : m.wpair_active) nwactive += a;
  put(out, nwactive);
  for (size_t p = 0; p < m.wpair_s.size(); ++p) {
    if (!m.wpair_active[p]) continue;
    put<std::int32_t>(out, m.wpair_s[p]);
    put<std::int32_t>(out, m.wpair_w[p]);
    putVec(out, m.any_friction ? m.wpair_shear[p] : Vec3::Zero());
    putVec(out, m.any_rolling ? m.wpair_roll[p] : Vec3::Zero());
  }
  if (m.any_mastic) {
    // Mastic scenes only (a scene without mastic keeps the format): the bond state of every pair in force.
    put(out, m.dissipated_mastic);
    std::int64_t nlive = 0;
    for (auto a : m.pair_live) nlive += a;
    put(out, nlive);
    for (size_t p = 0; p < m.pair_i.size(); ++p) {
      if (!m.pair_live[p]) continue;
      const MasticState& st = m.pair_mastic[p];
      put<std::int32_t>(out, m.pair_i[p]);
      put<std::int32_t>(out, m.pair_j[p]);
      put(out, st.fn);
      put(out, st.un_kelvin);
      put(out, st.un_dashpot);
      putVec(out, st.fs);
      putVec(out, st.us_kelvin);
    }
  }
  out.write(kEnd, sizeof(kEnd));
  if (!out) throw Error("checkpoint: write failed");
}

void World::loadCheckpoint(std::istream& in) {
  auto& m = *impl_;
  char magic[8];
  in.read(magic, sizeof(magic));
  const bool v1 = in && std::memcmp(magic, kMagicV1, sizeof(kMagicV1)) == 0;
  const bool v2 = in && std::memcmp(magic, kMagicV2, sizeof(kMagicV2)) == 0;
  const bool v3 = in && std::memcmp(magic, kMagicV3, sizeof(kMagicV3)) == 0;
  if (!in || (!v1 && !v2 && !v3 && std::memcmp(magic, kMagic, sizeof(kMagic)) != 0))
    throw Error("checkpoint: not a clumpkit dem checkpoint");
  Reader r{in};
  auto expect = [&](std::int64_t have, std::int64_t want, const char* what) {
    if (have != want)
      throw Error(std::string("checkpoint: ") + what + " " + std::to_string(have) +
                  " does not match the scene (" + std::to_string(want) + ")");
  };
  expect(r.get<std::int64_t>(), m.numClumps(), "clump count");
  expect(r.get<std::int64_t>(), m.numSpheres(), "sphere count");
  expect(r.get<std::int64_t>(), static_cast<std::int64_t>(m.walls.size()), "wall count");
  expect(r.get<std::int64_t>(), static_cast<std::int64_t>(m.materials.size()), "material count");
  expect(r.get<std::int64_t>(), static_cast<std::int64_t>(m.shapes.size()), "shape count");
  std::vector<ClumpId> ids_by_slot(static_cast<size_t>(m.numClumps()));
  {
    std::vector<std::uint8_t> seen(ids_by_slot.size(), 0);
    for (int c = 0; c < m.numClumps(); ++c) {
      const ClumpId id = v1 ? c : r.get<std::int32_t>();
      if (id < 0 || id >= m.numClumps() || seen[static_cast<size_t>(id)]++)
        throw Error("checkpoint: the clump order is not a permutation of the clumps");
      ids_by_slot[static_cast<size_t>(c)] = id;
    }
  }
  const bool sort_pending = !v1 && r.get<std::uint8_t>() != 0;
  const double dt = r.get<double>();
  const auto step = r.get<std::int64_t>();
  if (!(dt > 0.0) || step < 0) throw Error("checkpoint: bad time step or step count");
  const double diss_d = r.get<double>(), diss_f = r.get<double>();
  const int nc = m.numClumps();
  std::vector<Vec3> pos(nc), vel(nc), lm(nc), f(nc), t(nc);
  std::vector<Quat> q(nc);
  for (int c = 0; c < nc; ++c) {
    pos[c] = r.vec();
    const double w = r.get<double>(), x = r.get<double>(), y = r.get<double>(), z = r.get<double>();
    q[c] = Quat(w, x, y, z);
    vel[c] = r.vec();
    lm[c] = r.vec();
    f[c] = r.vec();
    t[c] = r.vec();
  }
  std::vector<WallState> walls = m.walls;
  std::vector<int> wall_contacts(walls.size());
  std::vector<double> wall_kn(walls.size());
  for (size_t w = 0; w < walls.size(); ++w) {
    WallState& s = walls[w];
    s.point = r.vec();
    s.normal = r.vec();
    s.velocity = r.vec();
    s.angular_velocity = r.vec();
    s.force = r.vec();
    s.work = r.get<double>();
    s.def.radius = r.get<double>();
    s.def.servo_target_force = r.get<double>();
    s.radial_velocity = v1 || v2 ? 0.0 : r.get<double>();
    if (!v1 && !v2 && !v3) {
      const auto motion = r.get<std::uint8_t>();
      if (motion != static_cast<std::uint8_t>(s.def.motion))
        throw Error("checkpoint: wall " + std::to_string(w) + " had motion kind " + std::to_string(motion) +
                    " when saved and has " + std::to_string(static_cast<int>(s.def.motion)) +
                    " in this world (set its motion, a prescribed pose included, before loading)");
    }
    wall_contacts[w] = static_cast<int>(r.get<std::int64_t>());
    wall_kn[w] = r.get<double>();
  }
  const auto np = r.get<std::int64_t>();
  if (np < 0 || np > static_cast<std::int64_t>(m.numSpheres()) * 64)
    throw Error("checkpoint: bad contact count");
  std::vector<int> oi(static_cast<size_t>(np)), oj(static_cast<size_t>(np));
  std::vector<Vec3> os(static_cast<size_t>(np)), orl(static_cast<size_t>(np));
  for (std::int64_t p = 0; p < np; ++p) {
    oi[p] = r.get<std::int32_t>();
    oj[p] = r.get<std::int32_t>();
    if (oi[p] < 0 || oi[p] >= m.numSpheres() || oj[p] < 0 || oj[p] >= m.numSpheres())
      throw Error("checkpoint: contact names a sphere that does not exist");
    os[p] = r.vec();
    orl[p] = r.vec();
  }
  const auto nwp = r.get<std::int64_t>();
  if (nwp < 0 ||
      nwp > static_cast<std::int64_t>(m.numSpheres()) * static_cast<std::int64_t>(walls.size() + 1))
    throw Error("checkpoint: bad wall contact count");
  std::vector<int> ws(static_cast<size_t>(nwp)), ww(static_cast<size_t>(nwp));
  std::vector<Vec3> wsh(static_cast<size_t>(nwp)), wro(static_cast<size_t>(nwp));
  for (std::int64_t p = 0; p < nwp; ++p) {
    ws[p] = r.get<std::int32_t>();
    ww[p] = r.get<std::int32_t>();
    if (ws[p] < 0 || ws[p] >= m.numSpheres() || ww[p] < 0 || ww[p] >= static_cast<int>(walls.size()))
      throw Error("checkpoint: wall contact names a sphere or wall that does not exist");
    wsh[p] = r.vec();
    wro[p] = r.vec();
  }
  bool mastic = false;
  for (const auto& mat : m.materials) mastic |= mat.mastic.model != MasticModel::None;
  double diss_m = 0.0;
  std::vector<int> bi, bj;
  std::vector<MasticState> bstate;
  if (mastic) {
    diss_m = r.get<double>();
    const auto nb = r.get<std::int64_t>();
    if (nb < 0 || nb > static_cast<std::int64_t>(m.numSpheres()) * 64)
      throw Error("checkpoint: bad mastic bond count");
    bi.resize(static_cast<size_t>(nb));
    bj.resize(static_cast<size_t>(nb));
    bstate.resize(static_cast<size_t>(nb));
    for (std::int64_t p = 0; p < nb; ++p) {
      bi[p] = r.get<std::int32_t>();
      bj[p] = r.get<std::int32_t>();
      if (bi[p] < 0 || bi[p] >= m.numSpheres() || bj[p] < 0 || bj[p] >= m.numSpheres())
        throw Error("checkpoint: mastic bond names a sphere that does not exist");
      MasticState& st = bstate[p];
      st.fn = r.get<double>();
      st.un_kelvin = r.get<double>();
      st.un_dashpot = r.get<double>();
      st.fs = r.vec();
      st.us_kelvin = r.vec();
    }
  }
  char end[8];
  in.read(end, sizeof(end));
  if (!in || std::memcmp(end, kEnd, sizeof(kEnd)) != 0) throw Error("checkpoint: truncated (no end marker)");

  if (!m.prepared) m.prepare();
  m.placeIdsInSlots(ids_by_slot);
  m.order_loaded = true;
  m.sort_pending = sort_pending;
  m.dt = dt;
  m.updateMasticCoefficients();
  m.step = step;
  m.time = static_cast<double>(step) * dt;
  m.dissipated_damping = diss_d;
  m.dissipated_friction = diss_f;
  m.pos.assign(pos.begin(), pos.end());
  m.orient.assign(q.begin(), q.end());
  m.vel.assign(vel.begin(), vel.end());
  m.ang_mom.assign(lm.begin(), lm.end());
  m.force.assign(f.begin(), f.end());
  m.torque.assign(t.begin(), t.end());
  m.walls = std::move(walls);
  m.wall_contacts = std::move(wall_contacts);
  m.wall_kn = std::move(wall_kn);
  m.wall_spring.assign(m.walls.size(), 0.0);
  m.old_i = std::move(oi);
  m.old_j = std::move(oj);
  m.old_shear = std::move(os);
  m.old_roll = std::move(orl);
  m.old_ws = std::move(ws);
  m.old_ww = std::move(ww);
  m.old_wshear = std::move(wsh);
  m.old_wroll = std::move(wro);
  m.dissipated_mastic = diss_m;
  m.old_bi = std::move(bi);
  m.old_bj = std::move(bj);
  m.old_bstate = std::move(bstate);
  m.pair_i.clear();
  m.pair_j.clear();
  m.pair_active.clear();
  m.wpair_s.clear();
  m.wpair_w.clear();
  m.wpair_active.clear();
  m.pair_live.clear();
  m.dirty = true;
  m.updateSpheres();
  m.rebuildNeighbours();
}

}  // namespace clumpkit::dem

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Peer benchmark scenes for clumpkit: the same clumps in LIGGGHTS, LAMMPS, Yade and clumpkit.

Standard library only (no numpy). Subcommands:

  state    --n N --seed S -o STATE.json
           deterministic clump templates (4-8 overlapping spheres each) and a falling lattice of N clumps
           in a box of plane walls; union mass properties computed here (exact 1-D column integration).
  bed      --state STATE.json --lammps-dump FINAL.dump -o BED.json
           turn a settled LAMMPS run into a dense-bed state (poses fitted to the templates, velocities 0).
  tile     --bed BED.json --times K -o BIG.json
           K x K copies of a settled bed side by side (the bed of K^2 N clumps from the bed of N).
  write    --state STATE.json --steps S -o DIR [--settle]
           write every code's input in DIR/{lammps,liggghts,yade,clumpkit}; --settle writes only a damped
           LAMMPS run that produces the dense bed.
  count    --state STATE.json --code CODE --final FILE [--map FILE]
           contact count (sphere-sphere between different clumps, sphere-wall) of a code's final state,
           with one geometric definition for every code: centre distance < r_i + r_j, wall gap < r.
  ligmap   --state STATE.json --dump STEP1.dump -o MAP.txt
           map LIGGGHTS atom ids to clumps by matching the inserted sphere positions.

Units SI. Quaternions (w, x, y, z) rotate the template frame into the world.
"""

import argparse
import json
import math
import os
import random
import sys

# ---------------------------------------------------------------------------------------------------------
# Fixed benchmark parameters (the same in every code; stated in README.md)
PARAMS = {
    "radius_min": 1.0e-3,  # m, member sphere radius range
    "radius_max": 2.0e-3,
    "bounding_radius_max": 4.5e-3,  # m, templates are rejected beyond this (keeps clumps aggregate-like)
    "density": 2650.0,  # kg/m^3
    "kn": 1.0e5,  # N/m normal spring (sphere-sphere and sphere-wall)
    "kt": 5.0e4,  # N/m tangential spring (incremental, Coulomb-capped)
    "friction": 0.5,
    "gravity": 9.81,
    "time_step": 2.0e-6,  # s  (about 0.1 sqrt(m_min / kn) for the lightest clump)
    "skin": 0.5e-3,  # m   Verlet skin, = 0.5 r_min (Yade's default verletDist)
    "templates": 10,
    "layers": 10,  # lattice layers; N = 1000 -> 10 x 10 x 10, 4000 -> 20 x 20 x 10
    "drop_velocity": -1.0,  # m/s initial vz, plus +-0.2 m/s random per component
    "velocity_jitter": 0.2,
    # settling run (LAMMPS, produces the dense bed): mass-proportional normal/tangential damping
    "settle_gamma_n": 2.0e4,  # 1/s   (F = -m_eff gamma_n v_n), zeta ~ 0.2-0.3
    "settle_gamma_t": 1.0e4,
    "settle_time_step": 3.0e-6,  # s (0.12 sqrt(m_min / kn), damped)
    "settle_steps": 40000,
    "settle_viscous_steps": 13000,  # then a global drag phase to remove what is left
    "settle_viscous_gamma": 5.0e-3,  # kg/s per atom
}


# ---------------------------------------------------------------------------------------------------------
# Small vector / quaternion helpers
def add(a, b):
  return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def sub(a, b):
  return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def scale(a, s):
  return [a[0] * s, a[1] * s, a[2] * s]


def dot(a, b):
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a):
  return math.sqrt(dot(a, a))


def quat_to_matrix(q):
  w, x, y, z = q
  return [
      [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
  ]


def mat_vec(m, v):
  return [dot(m[0], v), dot(m[1], v), dot(m[2], v)]


def random_unit(rng):
  while True:
    v = [rng.uniform(-1, 1) for _ in range(3)]
    n = norm(v)
    if 1e-3 < n <= 1.0:
      return scale(v, 1.0 / n)


def random_quaternion(rng):
  # Shoemake's uniform random rotation
  u1, u2, u3 = rng.random(), rng.random(), rng.random()
  a, b = math.sqrt(1 - u1), math.sqrt(u1)
  q = [b * math.cos(2 * math.pi * u3), a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2),
       b * math.sin(2 * math.pi * u3)]
  if q[0] < 0:
    q = [-c for c in q]
  return q


def jacobi_eigen(a, iterations=100):
  """Symmetric eigen-decomposition (cyclic Jacobi). Returns (values, vectors as columns)."""
  n = len(a)
  a = [row[:] for row in a]
  v = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
  for _ in range(iterations):
    off = sum(a[i][j] ** 2 for i in range(n) for j in range(n) if i != j)
    if off < 1e-30 * max(1e-300, sum(a[i][i] ** 2 for i in range(n))):
      break
    for p in range(n):
      for q in range(p + 1, n):
        if abs(a[p][q]) < 1e-300:
          continue
        theta = (a[q][q] - a[p][p]) / (2 * a[p][q])
        t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1))
        c = 1 / math.sqrt(t * t + 1)
        s = t * c
        for k in range(n):
          akp, akq = a[k][p], a[k][q]
          a[k][p] = c * akp - s * akq
          a[k][q] = s * akp + c * akq
        for k in range(n):
          apk, aqk = a[p][k], a[q][k]
          a[p][k] = c * apk - s * aqk
          a[q][k] = s * apk + c * aqk
        for k in range(n):
          vkp, vkq = v[k][p], v[k][q]
          v[k][p] = c * vkp - s * vkq
          v[k][q] = s * vkp + c * vkq
  return [a[i][i] for i in range(n)], v


def fit_pose(template_points, world_points):
  """Rigid fit world = p + R(q) template (Horn's quaternion method). Returns (p, q, rms)."""
  n = len(template_points)
  ct = scale([sum(p[i] for p in template_points) for i in range(3)], 1.0 / n)
  cw = scale([sum(p[i] for p in world_points) for i in range(3)], 1.0 / n)
  s = [[0.0] * 3 for _ in range(3)]
  for a, b in zip(template_points, world_points):
    da, db = sub(a, ct), sub(b, cw)
    for i in range(3):
      for j in range(3):
        s[i][j] += da[i] * db[j]
  sxx, sxy, sxz = s[0]
  syx, syy, syz = s[1]
  szx, szy, szz = s[2]
  k = [[sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
       [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
       [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
       [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz]]
  values, vectors = jacobi_eigen(k)
  best = max(range(4), key=lambda i: values[i])
  q = [vectors[i][best] for i in range(4)]
  nq = math.sqrt(sum(c * c for c in q))
  q = [c / nq for c in q]
  if q[0] < 0:
    q = [-c for c in q]
  r = quat_to_matrix(q)
  p = sub(cw, mat_vec(r, ct))
  rms = math.sqrt(sum(norm(sub(add(p, mat_vec(r, a)), b)) ** 2 for a, b in zip(template_points, world_points)) / n)
  return p, q, rms


# ---------------------------------------------------------------------------------------------------------
# Templates and mass properties
def union_mass_properties(spheres, density, cells=200):
  """Mass, centroid and inertia (about the centroid) of the union of spheres.

  Midpoint rule over (x, y) columns; along z the union of the spheres' chords is merged and integrated
  exactly, so the only error is the 2-D quadrature (relative ~1e-5 at 200 x 200 columns)."""
  lo = [min(c[i] - r for c, r in spheres) for i in range(3)]
  hi = [max(c[i] + r for c, r in spheres) for i in range(3)]
  hx, hy = (hi[0] - lo[0]) / cells, (hi[1] - lo[1]) / cells
  m0 = 0.0
  m1 = [0.0, 0.0, 0.0]
  m2 = [[0.0] * 3 for _ in range(3)]  # integral of x_i x_j
  for ix in range(cells):
    x = lo[0] + (ix + 0.5) * hx
    for iy in range(cells):
      y = lo[1] + (iy + 0.5) * hy
      chords = []
      for c, r in spheres:
        h2 = r * r - (x - c[0]) ** 2 - (y - c[1]) ** 2
        if h2 > 0:
          h = math.sqrt(h2)
          chords.append((c[2] - h, c[2] + h))
      if not chords:
        continue
      chords.sort()
      merged = [list(chords[0])]
      for a, b in chords[1:]:
        if a <= merged[-1][1]:
          merged[-1][1] = max(merged[-1][1], b)
        else:
          merged.append([a, b])
      length = sum(b - a for a, b in merged)
      iz = sum((b * b - a * a) / 2 for a, b in merged)
      izz = sum((b ** 3 - a ** 3) / 3 for a, b in merged)
      m0 += length
      m1[0] += x * length
      m1[1] += y * length
      m1[2] += iz
      m2[0][0] += x * x * length
      m2[1][1] += y * y * length
      m2[2][2] += izz
      m2[0][1] += x * y * length
      m2[0][2] += x * iz
      m2[1][2] += y * iz
  area = hx * hy
  volume = m0 * area
  centroid = [m1[i] * area / volume for i in range(3)]
  m2[1][0], m2[2][0], m2[2][1] = m2[0][1], m2[0][2], m2[1][2]
  second = [[m2[i][j] * area - volume * centroid[i] * centroid[j] for j in range(3)] for i in range(3)]
  trace = second[0][0] + second[1][1] + second[2][2]
  inertia = [[density * ((trace if i == j else 0.0) - second[i][j]) for j in range(3)] for i in range(3)]
  return density * volume, centroid, inertia


def summed_mass_properties(spheres, density):
  """Mass properties as Yade (default) and LAMMPS rigid/small take them: the plain sum of the spheres."""
  masses = [density * 4.0 / 3.0 * math.pi * r ** 3 for _, r in spheres]
  mass = sum(masses)
  com = [sum(m * c[i] for m, (c, _) in zip(masses, spheres)) / mass for i in range(3)]
  inertia = [[0.0] * 3 for _ in range(3)]
  for m, (c, r) in zip(masses, spheres):
    d = sub(c, com)
    d2 = dot(d, d)
    for i in range(3):
      for j in range(3):
        inertia[i][j] += m * ((0.4 * r * r + d2 if i == j else 0.0) - d[i] * d[j])
  return mass, com, inertia


def make_template(rng, n):
  p = PARAMS
  while True:
    spheres = [([0.0, 0.0, 0.0], rng.uniform(p["radius_min"], p["radius_max"]))]
    tries = 0
    while len(spheres) < n and tries < 1000:
      tries += 1
      parent_c, parent_r = rng.choice(spheres)
      r = rng.uniform(p["radius_min"], p["radius_max"])
      c = add(parent_c, scale(random_unit(rng), rng.uniform(0.3, 0.6) * (parent_r + r)))
      # overlap with the parent, but no member buried inside another one
      if any(norm(sub(c, oc)) < 0.3 * (r + orr) for oc, orr in spheres):
        continue
      spheres.append((c, r))
    if len(spheres) < n:
      continue
    mass, centroid, inertia = union_mass_properties(spheres, p["density"])
    spheres = [(sub(c, centroid), r) for c, r in spheres]  # template frame: union centroid at the origin
    bound = max(norm(c) + r for c, r in spheres)
    if bound > p["bounding_radius_max"]:
      continue
    smass, scom, sinertia = summed_mass_properties(spheres, p["density"])
    return {
        "spheres": [{"center": c, "radius": r} for c, r in spheres],
        "mass": mass,
        "centroid": [0.0, 0.0, 0.0],
        "inertia": inertia,
        "bounding_radius": bound,
        "summed": {"mass": smass, "centroid": scom, "inertia": sinertia},
    }


def template_points(t):
  return [s["center"] for s in t["spheres"]]


def world_spheres(state):
  """Yield (clump index, centre, radius) for every member sphere, in clump order, template order."""
  templates = state["templates"]
  for k, c in enumerate(state["clumps"]):
    t = templates[c["template"]]
    r = quat_to_matrix(c["orientation"])
    for s in t["spheres"]:
      yield k, add(c["position"], mat_vec(r, s["center"])), s["radius"]


# ---------------------------------------------------------------------------------------------------------
def cmd_state(args):
  p = PARAMS
  rng = random.Random(args.seed)
  # 4, 5, 6, 7, 8, 4, ... spheres: every size from 4 to 8 appears, 6 on average
  templates = [make_template(rng, 4 + i % 5) for i in range(p["templates"])]
  n = args.n
  layers = p["layers"]
  per_layer = math.ceil(n / layers)
  side = math.ceil(math.sqrt(per_layer))
  spacing = 2 * max(t["bounding_radius"] for t in templates) + 0.5e-3
  box = [side * spacing, side * spacing]
  clumps = []
  for k in range(n):
    layer, rest = divmod(k, side * side)
    iy, ix = divmod(rest, side)
    pos = [(ix + 0.5) * spacing, (iy + 0.5) * spacing, (layer + 0.5) * spacing]
    j = p["velocity_jitter"]
    vel = [rng.uniform(-j, j), rng.uniform(-j, j), p["drop_velocity"] + rng.uniform(-j, j)]
    clumps.append({"template": rng.randrange(len(templates)), "position": pos,
                   "orientation": random_quaternion(rng), "velocity": vel})
  height = math.ceil(n / (side * side)) * spacing
  state = {
      "format": "clumpkit-peer-bench", "variant": "falling", "seed": args.seed, "params": p,
      "box": {"x": [0.0, box[0]], "y": [0.0, box[1]], "z": [0.0, height + 0.05]},
      "templates": templates, "clumps": clumps,
  }
  write_json(args.output, state)
  masses = [t["mass"] for t in templates]
  ratio = [t["summed"]["mass"] / t["mass"] for t in templates]
  nsph = sum(len(templates[c["template"]]["spheres"]) for c in clumps)
  print(f"{args.output}: {n} clumps, {nsph} spheres, box {box[0]*1e3:.1f} x {box[1]*1e3:.1f} mm, "
        f"lattice {side}x{side}x{math.ceil(n / (side * side))}, spacing {spacing*1e3:.2f} mm; "
        f"union mass {min(masses):.3e}..{max(masses):.3e} kg, sum/union {min(ratio):.2f}..{max(ratio):.2f}; "
        f"sqrt(m_min/kn) = {math.sqrt(min(masses) / p['kn']):.2e} s, dt = {p['time_step']:.1e} s")


def write_json(path, obj):
  tmp = path + ".tmp"
  with open(tmp, "w") as f:
    json.dump(obj, f, indent=1)
  os.replace(tmp, path)


def read_json(path):
  with open(path) as f:
    return json.load(f)


def read_lammps_dump(path):
  """Atoms of a LAMMPS/LIGGGHTS custom dump (last snapshot) as dicts keyed by column name."""
  with open(path) as f:
    lines = f.read().splitlines()
  start = max(i for i, l in enumerate(lines) if l.startswith("ITEM: TIMESTEP"))
  i = start
  while not lines[i].startswith("ITEM: ATOMS"):
    i += 1
  cols = lines[i].split()[2:]
  atoms = []
  for l in lines[i + 1:]:
    if l.startswith("ITEM:"):
      break
    v = l.split()
    if v:
      atoms.append({c: float(x) for c, x in zip(cols, v)})
  return atoms


def cmd_bed(args):
  state = read_json(args.state)
  atoms = read_lammps_dump(args.lammps_dump)
  by_clump = {}
  for a in atoms:
    by_clump.setdefault(int(a["mol"]) - 1, []).append(a)
  worst = 0.0
  for k, c in enumerate(state["clumps"]):
    members = sorted(by_clump[k], key=lambda a: a["id"])
    t = state["templates"][c["template"]]
    pts = [[a["x"], a["y"], a["z"]] for a in members]
    pos, q, rms = fit_pose(template_points(t), pts)
    worst = max(worst, rms)
    c["position"], c["orientation"], c["velocity"] = pos, q, [0.0, 0.0, 0.0]
  top = max(ctr[2] + r for _, ctr, r in world_spheres(state))
  state["variant"] = "bed"
  state["box"]["z"] = [0.0, top + 0.02]
  write_json(args.output, state)
  print(f"{args.output}: dense bed of {len(state['clumps'])} clumps, top {top*1e3:.1f} mm, "
        f"pose fit rms {worst:.2e} m")


def cmd_tile(args):
  """A bed of k^2 N clumps: k x k copies of a settled bed of N, side by side (the falling lattices of N and
  k^2 N clumps have boxes of exactly 1 and k cells per side, so the copies fill the larger box)."""
  bed = read_json(args.bed)
  k = args.times
  lx = bed["box"]["x"][1] - bed["box"]["x"][0]
  ly = bed["box"]["y"][1] - bed["box"]["y"][0]
  clumps = []
  for j in range(k):
    for i in range(k):
      for c in bed["clumps"]:
        d = dict(c)
        d["position"] = [c["position"][0] + i * lx, c["position"][1] + j * ly, c["position"][2]]
        clumps.append(d)
  bed["clumps"] = clumps
  bed["box"]["x"] = [bed["box"]["x"][0], bed["box"]["x"][0] + k * lx]
  bed["box"]["y"] = [bed["box"]["y"][0], bed["box"]["y"][0] + k * ly]
  bed["tiled_from"] = {"bed": os.path.basename(args.bed), "times": k}
  write_json(args.output, bed)
  print(f"{args.output}: dense bed of {len(clumps)} clumps ({k} x {k} copies of {os.path.basename(args.bed)})")


# ---------------------------------------------------------------------------------------------------------
# Writers
def fmt(x):
  return repr(float(x))


def write_lammps(state, steps, d, settle=False):
  p = PARAMS
  os.makedirs(d, exist_ok=True)
  spheres = list(world_spheres(state))
  bx, by, bz = state["box"]["x"], state["box"]["y"], state["box"]["z"]
  with open(os.path.join(d, "data.lmp"), "w") as f:
    f.write("clumpkit peer benchmark (atom_style sphere + fix property/atom mol)\n\n")
    f.write(f"{len(spheres)} atoms\n1 atom types\n\n")
    f.write(f"{fmt(bx[0])} {fmt(bx[1])} xlo xhi\n{fmt(by[0])} {fmt(by[1])} ylo yhi\n"
            f"{fmt(bz[0])} {fmt(bz[1])} zlo zhi\n\nAtoms # sphere\n\n")
    for i, (k, c, r) in enumerate(spheres):
      f.write(f"{i + 1} 1 {fmt(2 * r)} {fmt(p['density'])} {fmt(c[0])} {fmt(c[1])} {fmt(c[2])}\n")
    f.write("\nVelocities\n\n")
    for i, (k, c, r) in enumerate(spheres):
      v = state["clumps"][k]["velocity"]
      f.write(f"{i + 1} {fmt(v[0])} {fmt(v[1])} {fmt(v[2])} 0 0 0\n")
    f.write("\nMolecules\n\n")
    for i, (k, c, r) in enumerate(spheres):
      f.write(f"{i + 1} {k + 1}\n")
  gn, gt, damp = (p["settle_gamma_n"], p["settle_gamma_t"], 1) if settle else (0.0, 0.0, 0)
  gran = f"{fmt(p['kn'])} {fmt(p['kt'])} {fmt(gn)} {fmt(gt)} {fmt(p['friction'])} {damp}"
  bound = max(t["bounding_radius"] for t in state["templates"])
  lines = [
      "# clumpkit peer benchmark: LAMMPS fix rigid/small (member-sphere sum mass/inertia convention)",
      "units si", "atom_style sphere", "atom_modify map array", "boundary f f fm", "newton off",
      f"comm_modify vel yes cutoff {fmt(2 * bound + 2 * p['skin'])}", "processors * * 1",
      "fix pm all property/atom mol ghost yes",
      "read_data data.lmp fix pm NULL Molecules",
      f"pair_style gran/hooke/history {gran}", "pair_coeff * *",
      f"neighbor {fmt(p['skin'])} bin", "neigh_modify delay 0 every 1 check yes exclude molecule/intra all",
      "fix rb all rigid/small molecule",
      f"fix grav all gravity {fmt(p['gravity'])} vector 0 0 -1",
      f"fix wx all wall/gran hooke/history {gran} xplane {fmt(bx[0])} {fmt(bx[1])}",
      f"fix wy all wall/gran hooke/history {gran} yplane {fmt(by[0])} {fmt(by[1])}",
      f"fix wz all wall/gran hooke/history {gran} zplane {fmt(bz[0])} NULL",
      f"timestep {fmt(p['settle_time_step'] if settle else p['time_step'])}", "compute kea all ke/atom", "compute ket all reduce sum c_kea",
      "thermo_style custom step atoms c_ket cpu", "thermo_modify lost error",
      f"thermo {max(1, steps // 10)}",
  ]
  if settle:
    lines += [f"run {p['settle_steps']}", f"fix drag all viscous {fmt(p['settle_viscous_gamma'])}",
              f"run {p['settle_viscous_steps']}", "unfix drag", "run 0"]
  else:
    lines += [f"run {steps}"]
  lines += ['write_dump all custom final.dump id mol x y z radius modify format float %.17g']
  with open(os.path.join(d, "in.lmp"), "w") as f:
    f.write("\n".join(lines) + "\n")


def primes_from(start, count):
  out, n = [], start
  while len(out) < count:
    n += 1
    if n > 1 and all(n % d for d in range(2, int(math.isqrt(n)) + 1)):
      out.append(n)
  return out


def write_liggghts(state, steps, d):
  p = PARAMS
  os.makedirs(d, exist_ok=True)
  templates, clumps = state["templates"], state["clumps"]
  bx, by, bz = state["box"]["x"], state["box"]["y"], state["box"]["z"]
  seeds = primes_from(15485863, 2 * len(templates) + 1)
  g = "model hooke/stiffness tangential history"
  lines = [
      "# clumpkit peer benchmark: LIGGGHTS fix multisphere (union mass/inertia, given explicitly)",
      "atom_style sphere", "atom_modify map array", "boundary f f fm", "newton off",
      "communicate single vel yes", "units si", "processors * * 1",
      f"region domain block {fmt(bx[0])} {fmt(bx[1])} {fmt(by[0])} {fmt(by[1])} {fmt(bz[0])} {fmt(bz[1])} "
      "units box",
      "create_box 1 domain", f"neighbor {fmt(p['skin'])} bin", "neigh_modify delay 0",
      f"fix m1 all property/global kn peratomtypepair 1 {fmt(p['kn'])}",
      f"fix m2 all property/global kt peratomtypepair 1 {fmt(p['kt'])}",
      "fix m3 all property/global gamman peratomtypepair 1 0.0",
      "fix m4 all property/global gammat peratomtypepair 1 0.0",
      f"fix m5 all property/global coefficientFriction peratomtypepair 1 {fmt(p['friction'])}",
      f"pair_style gran {g}", "pair_coeff * *", f"timestep {fmt(p['time_step'])}",
      f"fix grav all gravity {fmt(p['gravity'])} vector 0.0 0.0 -1.0",
      f"fix wx0 all wall/gran {g} primitive type 1 xplane {fmt(bx[0])}",
      f"fix wx1 all wall/gran {g} primitive type 1 xplane {fmt(bx[1])}",
      f"fix wy0 all wall/gran {g} primitive type 1 yplane {fmt(by[0])}",
      f"fix wy1 all wall/gran {g} primitive type 1 yplane {fmt(by[1])}",
      f"fix wz0 all wall/gran {g} primitive type 1 zplane {fmt(bz[0])}",
  ]
  for t_index, t in enumerate(templates):
    name = f"template{t_index + 1}.txt"
    with open(os.path.join(d, name), "w") as f:
      for s in t["spheres"]:
        c = s["center"]
        f.write(f"{fmt(c[0])} {fmt(c[1])} {fmt(c[2])} {fmt(s['radius'])}\n")
    i = t["inertia"]
    lines.append(
        f"fix pts{t_index + 1} all particletemplate/multisphere {seeds[2 * t_index]} atom_type 1 "
        f"density constant {fmt(p['density'])} nspheres {len(t['spheres'])} ntry 100000 spheres file {name} "
        f"scale 1.0 type {t_index + 1} mass {fmt(t['mass'])} inertia_tensor {fmt(i[0][0])} {fmt(i[0][1])} "
        f"{fmt(i[0][2])} {fmt(i[1][1])} {fmt(i[1][2])} {fmt(i[2][2])} use_density")
    lines.append(f"fix pdd{t_index + 1} all particledistribution/discrete {seeds[2 * t_index + 1]} 1 "
                 f"pts{t_index + 1} 1.0")
  lines.append("fix ms all multisphere")
  # One tiny insertion region per clump: LIGGGHTS builds multisphere bodies only by insertion; with
  # 'orientation constant' and no overlap check each clump lands where the state says (to ~1e-12 m).
  eps = 1e-12
  for k, c in enumerate(clumps):
    x, q, v = c["position"], c["orientation"], c["velocity"]
    lines.append(f"region r{k} block {fmt(x[0] - eps)} {fmt(x[0] + eps)} {fmt(x[1] - eps)} {fmt(x[1] + eps)} "
                 f"{fmt(x[2] - eps)} {fmt(x[2] + eps)} units box volume_limit 1e-45")
    lines.append(f"fix i{k} all insert/pack seed {seeds[-1]} distributiontemplate pdd{c['template'] + 1} "
                 f"insert_every once overlapcheck no all_in no verbose no orientation constant {fmt(q[0])} "
                 f"{fmt(q[1])} {fmt(q[2])} {fmt(q[3])} vel constant {fmt(v[0])} {fmt(v[1])} {fmt(v[2])} "
                 f"region r{k} particles_in_region 1 ntry_mc 1001")
  lines += ["thermo_style custom step atoms ke cpu", "thermo 1", "run 1"]
  lines += [f"unfix i{k}" for k in range(len(clumps))]
  lines += [
      'write_dump all custom inserted.dump id type x y z radius modify format "%d %d %.17g %.17g %.17g %.17g"',
      f"thermo {max(1, steps // 10)}", f"run {steps}",
      'write_dump all custom final.dump id type x y z radius modify format "%d %d %.17g %.17g %.17g %.17g"',
  ]
  with open(os.path.join(d, "in.liggghts"), "w") as f:
    f.write("\n".join(lines) + "\n")


YADE_SCRIPT = r'''# clumpkit peer benchmark: Yade clumps (default: member-sphere sum mass/inertia convention)
import json, math, os, sys, time
here = os.getcwd()  # run from the folder holding config.json (Yade sets __file__ to itself)
cfg = json.load(open(os.path.join(here, "config.json")))
p = cfg["params"]
# ViscElMat with explicit springs: a contact gets kn1*kn2/(kn1+kn2), so each material carries 2 kn.
mat = O.materials.append(ViscElMat(kn=2 * p["kn"], ks=2 * p["kt"], cn=0.0, cs=0.0, density=p["density"],
                                   frictionAngle=math.atan(p["friction"])))
bx, by, bz = cfg["box"]["x"], cfg["box"]["y"], cfg["box"]["z"]
O.bodies.append([wall(bx[0], axis=0, sense=1, material=mat), wall(bx[1], axis=0, sense=-1, material=mat),
                 wall(by[0], axis=1, sense=1, material=mat), wall(by[1], axis=1, sense=-1, material=mat),
                 wall(bz[0], axis=2, sense=1, material=mat)])
members = {}
for line in open(os.path.join(here, "spheres.txt")):
    k, x, y, z, r = line.split()
    members.setdefault(int(k), []).append(sphere((float(x), float(y), float(z)), float(r), material=mat))
clump_ids = []
for k in range(len(cfg["velocities"])):
    cid, _ = O.bodies.appendClumped(members[k])
    O.bodies[cid].state.vel = Vector3(*cfg["velocities"][k])
    clump_ids.append(cid)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                    [Ip2_ViscElMat_ViscElMat_ViscElPhys()], [Law2_ScGeom_ViscElPhys_Basic()]),
    NewtonIntegrator(damping=0.0, gravity=(0, 0, -p["gravity"])),
]
O.dt = p["time_step"]
steps = cfg["steps"]
t0, c0 = time.time(), time.process_time()
O.run(steps, True)
loop, loop_cpu = time.time() - t0, time.process_time() - c0
index = {cid: k for k, cid in enumerate(clump_ids)}
with open(os.path.join(here, "final.txt"), "w") as f:
    for b in O.bodies:
        if isinstance(b.shape, Sphere) and b.clumpId in index:
            f.write("%d %.17g %.17g %.17g %.17g\n" % (index[b.clumpId], b.state.pos[0], b.state.pos[1],
                                                     b.state.pos[2], b.shape.radius))
print("YADE_LOOP_TIME %.6f steps %d threads %d cpu %.6f" % (loop, steps, O.numThreads, loop_cpu))
sys.stdout.flush()
'''


def write_yade(state, steps, d):
  os.makedirs(d, exist_ok=True)
  with open(os.path.join(d, "spheres.txt"), "w") as f:
    for k, c, r in world_spheres(state):
      f.write(f"{k} {fmt(c[0])} {fmt(c[1])} {fmt(c[2])} {fmt(r)}\n")
  write_json(os.path.join(d, "config.json"), {
      "params": PARAMS, "box": state["box"], "steps": steps,
      "velocities": [c["velocity"] for c in state["clumps"]]})
  with open(os.path.join(d, "scene.py"), "w") as f:
    f.write(YADE_SCRIPT)


def write_clumpkit(state, steps, d):
  p = PARAMS
  os.makedirs(d, exist_ok=True)
  bx, by, bz = state["box"]["x"], state["box"]["y"], state["box"]["z"]
  scene = {
      "description": f"peer benchmark ({state['variant']}, {len(state['clumps'])} clumps), tests/bench/peers",
      "gravity": [0.0, 0.0, -p["gravity"]], "time_step": p["time_step"], "steps": steps,
      "verlet_skin": p["skin"],
      "materials": {"stone": {"density": p["density"], "contact": "linear", "normal_stiffness": p["kn"],
                              "tangential_stiffness": p["kt"], "friction": p["friction"], "restitution": 1.0,
                              "rolling_friction": 0.0, "local_damping": 0.0}},
      "templates": {f"t{i}": {"spheres": t["spheres"], "mass": t["mass"], "centroid": t["centroid"],
                              "inertia": t["inertia"]} for i, t in enumerate(state["templates"])},
      "clumps": [{"template": f"t{c['template']}", "material": "stone", "position": c["position"],
                  "orientation": c["orientation"], "velocity": c["velocity"], "angular_velocity": [0.0, 0.0, 0.0]}
                 for c in state["clumps"]],
      "walls": [
          {"type": "plane", "point": [bx[0], 0.0, 0.0], "normal": [1.0, 0.0, 0.0], "material": "stone"},
          {"type": "plane", "point": [bx[1], 0.0, 0.0], "normal": [-1.0, 0.0, 0.0], "material": "stone"},
          {"type": "plane", "point": [0.0, by[0], 0.0], "normal": [0.0, 1.0, 0.0], "material": "stone"},
          {"type": "plane", "point": [0.0, by[1], 0.0], "normal": [0.0, -1.0, 0.0], "material": "stone"},
          {"type": "plane", "point": [0.0, 0.0, bz[0]], "normal": [0.0, 0.0, 1.0], "material": "stone"},
      ],
      "output": {"every": steps, "energy": True, "trajectory": True, "vtu": False, "checkpoint_every": 0},
  }
  write_json(os.path.join(d, "scene.json"), scene)


def cmd_write(args):
  state = read_json(args.state)
  if args.settle:
    write_lammps(state, PARAMS["settle_steps"], os.path.join(args.output, "lammps"), settle=True)
    return
  write_lammps(state, args.steps, os.path.join(args.output, "lammps"))
  write_liggghts(state, args.steps, os.path.join(args.output, "liggghts"))
  write_yade(state, args.steps, os.path.join(args.output, "yade"))
  write_clumpkit(state, args.steps, os.path.join(args.output, "clumpkit"))


# ---------------------------------------------------------------------------------------------------------
# Contact counting on final states
def count_contacts(spheres, box):
  """spheres: list of (clump, centre, radius). Returns (sphere-sphere pairs, sphere-wall contacts)."""
  rmax = max(r for _, _, r in spheres)
  cell = 2 * rmax
  grid = {}
  for i, (_, c, _) in enumerate(spheres):
    grid.setdefault(tuple(int(math.floor(c[j] / cell)) for j in range(3)), []).append(i)
  ss = 0
  for key, members in grid.items():
    neighbours = []
    for dx in (-1, 0, 1):
      for dy in (-1, 0, 1):
        for dz in (-1, 0, 1):
          neighbours.extend(grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()))
    for i in members:
      ki, ci, ri = spheres[i]
      for j in neighbours:
        if j <= i:
          continue
        kj, cj, rj = spheres[j]
        if ki == kj:
          continue
        d2 = (ci[0] - cj[0]) ** 2 + (ci[1] - cj[1]) ** 2 + (ci[2] - cj[2]) ** 2
        if d2 < (ri + rj) ** 2:
          ss += 1
  sw = 0
  bx, by, bz = box["x"], box["y"], box["z"]
  for _, c, r in spheres:
    sw += (c[0] - bx[0] < r) + (bx[1] - c[0] < r) + (c[1] - by[0] < r) + (by[1] - c[1] < r) + (c[2] - bz[0] < r)
  return ss, sw


def read_map(path):
  m = {}
  with open(path) as f:
    for line in f:
      a, k = line.split()
      m[int(a)] = int(k)
  return m


def final_spheres(state, code, path, map_path=None):
  if code == "lammps":
    return [(int(a["mol"]) - 1, [a["x"], a["y"], a["z"]], a["radius"]) for a in read_lammps_dump(path)]
  if code == "liggghts":
    m = read_map(map_path)
    return [(m[int(a["id"])], [a["x"], a["y"], a["z"]], a["radius"]) for a in read_lammps_dump(path)]
  if code == "yade":
    out = []
    with open(path) as f:
      for line in f:
        k, x, y, z, r = line.split()
        out.append((int(k), [float(x), float(y), float(z)], float(r)))
    return out
  if code == "clumpkit":
    rows = {}
    with open(path) as f:
      header = f.readline().strip().split(",")
      for line in f:
        v = dict(zip(header, line.strip().split(",")))
        rows.setdefault(int(v["step"]), {})[int(v["id"])] = v
    last = rows[max(rows)]
    st = {"templates": state["templates"], "clumps": []}
    for k in range(len(state["clumps"])):
      v = last[k]
      st["clumps"].append({"template": state["clumps"][k]["template"],
                           "position": [float(v["x"]), float(v["y"]), float(v["z"])],
                           "orientation": [float(v["qw"]), float(v["qx"]), float(v["qy"]), float(v["qz"])]})
    return list(world_spheres(st))
  raise SystemExit(f"count: unknown code {code}")


def cmd_count(args):
  state = read_json(args.state)
  spheres = final_spheres(state, args.code, args.final, args.map)
  expected = sum(len(state["templates"][c["template"]]["spheres"]) for c in state["clumps"])
  if len(spheres) != expected:
    print(f"count: {args.final} has {len(spheres)} spheres, the scene has {expected}", file=sys.stderr)
    sys.exit(2)
  ss, sw = count_contacts(spheres, state["box"])
  print(f"{ss} {sw}")


def cmd_ligmap(args):
  state = read_json(args.state)
  target = list(world_spheres(state))
  cell = 1e-3
  grid = {}
  for i, (_, c, _) in enumerate(target):
    grid.setdefault(tuple(int(math.floor(c[j] / cell)) for j in range(3)), []).append(i)
  worst = 0.0
  used = set()
  out = []
  for a in read_lammps_dump(args.dump):
    x = [a["x"], a["y"], a["z"]]
    key = tuple(int(math.floor(x[j] / cell)) for j in range(3))
    best, bd = None, 1e9
    for dx in (-1, 0, 1):
      for dy in (-1, 0, 1):
        for dz in (-1, 0, 1):
          for i in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
            d = norm(sub(x, target[i][1]))
            if d < bd:
              best, bd = i, d
    if best is None or best in used:
      raise SystemExit(f"ligmap: atom {int(a['id'])} at {x} matches no inserted sphere")
    used.add(best)
    worst = max(worst, bd)
    out.append(f"{int(a['id'])} {target[best][0]}")
  if len(used) != len(target):
    raise SystemExit(f"ligmap: {len(used)} of {len(target)} spheres inserted")
  with open(args.output, "w") as f:
    f.write("\n".join(out) + "\n")
  print(f"{args.output}: {len(used)} atoms mapped, worst position error {worst:.2e} m")


def main():
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  sp = ap.add_subparsers(dest="cmd", required=True)
  a = sp.add_parser("state")
  a.add_argument("--n", type=int, required=True)
  a.add_argument("--seed", type=int, default=20261213)
  a.add_argument("-o", "--output", required=True)
  a = sp.add_parser("bed")
  a.add_argument("--state", required=True)
  a.add_argument("--lammps-dump", required=True)
  a.add_argument("-o", "--output", required=True)
  a = sp.add_parser("tile")
  a.add_argument("--bed", required=True)
  a.add_argument("--times", type=int, required=True)
  a.add_argument("-o", "--output", required=True)
  a = sp.add_parser("write")
  a.add_argument("--state", required=True)
  a.add_argument("--steps", type=int, default=20000)
  a.add_argument("--settle", action="store_true")
  a.add_argument("-o", "--output", required=True)
  a = sp.add_parser("count")
  a.add_argument("--state", required=True)
  a.add_argument("--code", required=True)
  a.add_argument("--final", required=True)
  a.add_argument("--map")
  a = sp.add_parser("ligmap")
  a.add_argument("--state", required=True)
  a.add_argument("--dump", required=True)
  a.add_argument("-o", "--output", required=True)
  args = ap.parse_args()
  {"state": cmd_state, "bed": cmd_bed, "tile": cmd_tile, "write": cmd_write, "count": cmd_count, "ligmap": cmd_ligmap}[args.cmd](args)


if __name__ == "__main__":
  main()

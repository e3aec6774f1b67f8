// SPDX-License-Identifier: BSD-3-Clause
// The dynamics world: rigid clumps of spheres, walls, contacts and the time step.
// Units: SI throughout (m, kg, s, N). Quaternions are written (w, x, y, z) and rotate body into world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace clumpkit::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;  // note: Eigen's constructor order is (w, x, y, z)

/// Configuration and I/O errors. The message names the offending key, JSON path or file.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using ShapeId = std::int32_t;
using MaterialId = std::int32_t;
using ClumpId = std::int32_t;
using WallId = std::int32_t;

enum class ContactLaw { Linear, Hertz };

/// Mastic (binder plus fines) between stones: a bond between member spheres of different clumps whose
/// surface gap g = |x_j - x_i| - r_i - r_j is below the film thickness `gap`. It acts in addition to the
/// stone contact law, on sphere pairs only (not on walls). The bond's normal displacement is the film's
/// compression u_n = gap - g (> 0 squeezed), its shear displacement the integral of the tangential relative
/// velocity since the bond formed; the bond breaks (state dropped) when g reaches `gap` again.
///   Linear:  F_n = k_n u_n + c_n du_n/dt,  F_s = k_s u_s + c_s du_s/dt.
///   Burgers: Maxwell (K_m, C_m) in series with Kelvin (K_k || C_k), separately in normal and shear;
///            creep under a constant force F: u(t) = F [1/K_m + t/C_m + (1 - exp(-K_k t/C_k))/K_k].
///   Film:    a viscous film of mastic coating both stones (`gap` = the two coats together), sized by
///            the sphere pair's effective radius R* = r_i r_j / (r_i + r_j). Normal: a Kelvin-Voigt element,
///            the cushion's spring E_f R* in parallel with Reynolds squeeze flow 6 pi eta R*^2 / (h
///            drainage), force max(0, E_f R* (gap - g) + c v_n): a film under a steady load F gives way as
///            the squeeze flow allows and holds at F / (E_f R*); shear: the sliding drag 6 pi eta R* (8/15
///            ln(R* / h) + 0.9588) v_s (Goldman, Cox and Brenner 1967) and, with film_friction mu_f > 0, the
///            fines' friction: an incremental shear spring k_s = max(E_f R* / 2, mu_f F_n / min_gap) (carried
///            like the stones' friction spring) slipping at mu_f times the film's normal force. h = max(g,
///            min_gap) is the film left between the stones. For stability with tens of films on a clump, each
///            pair's drag is capped at m_s / (10 dt) and its spring at m_s / (10 dt^2), m_s the smaller of
///            the two clumps' mass divided by its sphere pairs within a film's reach, so that a clump's films
///            together stay within what an explicit step holds.
/// Constants of Linear and Burgers are per member-sphere pair (N/m, N s/m), like the linear stone law;
/// Film's are material properties (Pa, Pa s). Two materials bond when both have a mastic model (the same
/// one); constants mix as harmonic means, the gap and min_gap as the mean.
enum class MasticModel { None, Linear, Burgers, Film };

struct MasticDef {
  MasticModel model = MasticModel::None;
  double gap = 0.0;  ///< m, film thickness: bonds form below this surface gap
  // Linear
  double normal_stiffness = 0.0, shear_stiffness = 0.0;  ///< N/m
  double normal_damping = 0.0, shear_damping = 0.0;      ///< N s/m (optional dashpots)
  // Burgers, normal (n) and shear (s): Maxwell spring and dashpot, Kelvin spring and dashpot
  double kn_maxwell = 0.0, cn_maxwell = 0.0, kn_kelvin = 0.0, cn_kelvin = 0.0;  ///< N/m, N s/m
  double ks_maxwell = 0.0, cs_maxwell = 0.0, ks_kelvin = 0.0, cs_kelvin = 0.0;  ///< N/m, N s/m
  // Film
  double film_modulus = 0.0;    ///< E_f, Pa (> 0): the cushion's stiffness per unit R*
  double film_viscosity = 0.0;  ///< eta, Pa s (>= 0), as the simulation's time scale needs it
  double min_gap = 0.0;         ///< m (> 0, below `gap`): thinnest film the squeeze-flow law sees
  double film_friction = 0.0;   ///< mu_f (>= 0): Coulomb limit of the film's shear spring, 0 = none
  /// lambda (>= 0): the fines' remoulding. A film sheared by its own thickness h lets lambda times the
  /// cushion's compression flow away while it stays compressed (shared by film_drainage), so that shear, not
  /// a steady load, densifies the mastic; 0 = an elastic cushion.
  double film_remoulding = 0.0;
  /// In (0, 1]: the share of the squeeze flow that can go; an application lowers it as the voids the
  /// squeezed mastic drains into close off (clumpkit compact: the air voids below interconnection).
  double film_drainage = 1.0;
};

struct MaterialDef {
  std::string name;
  double density = 2650.0;  ///< kg/m^3
  ContactLaw contact = ContactLaw::Linear;
  double normal_stiffness = 1e6;      ///< N/m (linear)
  double tangential_stiffness = 5e5;  ///< N/m (linear)
  double youngs_modulus = 1e9;        ///< Pa (hertz)
  double poisson_ratio = 0.25;        ///< (hertz)
  double friction = 0.5;              ///< Coulomb coefficient
  double restitution = 0.5;           ///< normal coefficient of restitution, sets the dashpot
  double rolling_friction = 0.0;      ///< EPSD rolling resistance coefficient, 0 = off
  double local_damping = 0.0;         ///< PFC local (non-viscous) damping, 0 = off
  MasticDef mastic;                   ///< bond to other clumps across a thin film; model None = off
};

struct SphereDef {
  Vec3 center = Vec3::Zero();  ///< template frame, m
  double radius = 0.0;         ///< m
};

/// A rigid shape stored once; clumps refer to it. Mass properties are per unit density unless `mass` is
/// given (> 0), in which case `mass` and `inertia` are absolute and the material density is not used.
struct ClumpShapeDef {
  std::string name;
  std::vector<SphereDef> spheres;           ///< template frame, m
  double volume = 0.0;                      ///< m^3; <= 0: computed from the union of the spheres
  Vec3 centroid = Vec3::Zero();             ///< template frame (used when volume > 0 or mass > 0)
  Mat3 inertia_per_density = Mat3::Zero();  ///< about the centroid, template frame, m^5
  double mass = 0.0;                        ///< kg, > 0 overrides density * volume
  Mat3 inertia = Mat3::Zero();              ///< kg m^2 about the centroid, template frame (with mass)
};

struct ClumpDef {
  ShapeId shape = 0;
  MaterialId material = 0;
  Vec3 position = Vec3::Zero();          ///< world position of the centre of mass
  Quat orientation = Quat::Identity();   ///< rotates the template frame into the world
  Vec3 velocity = Vec3::Zero();          ///< world frame
  Vec3 angular_velocity = Vec3::Zero();  ///< world frame
};

enum class WallType { Plane, Disk, Cylinder };
/// Fixed; Velocity: constant translation; Rotation: constant turn of the normal about `point`; Servo: holds
/// a force; Prescribed: the pose is a function of time (WallDef::pose).
enum class WallMotion { Fixed, Velocity, Rotation, Servo, Prescribed };

struct WallState;

/// Where a prescribed wall is at a time, and how fast it moves there: the contacts take the wall surface's
/// velocity as velocity + angular_velocity x (x - point).
struct WallPose {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();  ///< normalised by the world
  Vec3 velocity = Vec3::Zero();
  Vec3 angular_velocity = Vec3::Zero();
};

/// A prescribed motion: the pose at `time` (s), given every wall's state before this step's motion (so a
/// wall may follow another, as a gyratory mould tilts about the mid-height under a servo platen). Called
/// once a step, on one thread, with the time the step ends at, when the step's forces act; it must depend
/// only on its arguments (and constants) for a run to give the same bits on any thread count and after a
/// checkpoint, and it must not throw (with threads it runs inside the parallel region).
using WallPoseFunction = std::function<WallPose(double time, const std::vector<WallState>& walls)>;

struct WallDef {
  WallType type = WallType::Plane;
  MaterialId material = 0;
  Vec3 point = Vec3::Zero();    ///< plane/disk: a point on it; cylinder: a point on the axis
  Vec3 normal = Vec3::UnitZ();  ///< plane/disk: side the particles are on; cylinder: the axis
  double radius = 0.0;          ///< disk radius, or cylinder radius (particles inside)
  WallMotion motion = WallMotion::Fixed;
  Vec3 velocity = Vec3::Zero();          ///< Velocity: translation, m/s
  Vec3 angular_velocity = Vec3::Zero();  ///< Rotation: about `point`, rad/s
  // Servo: holds a target force (N) on the wall: a plane or disk moves along `normal`, a cylinder changes
  // its radius (the force is then the sum of the normal forces on it, outward).
  double servo_target_force = 0.0;
  double servo_gain = 0.5;       ///< alpha < 1 in PFC's G = alpha A / (k_n N_c dt)
  double servo_max_speed = 1.0;  ///< m/s cap
  /// Prescribed: the pose as a function of time (MercuryDPM's prescribed position and orientation). Not
  /// part of a checkpoint: a world rebuilt to load one sets it again.
  WallPoseFunction pose;
};

/// Current state of a wall (pose may be driven by the application between steps).
struct WallState {
  WallDef def;
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  Vec3 velocity = Vec3::Zero();
  Vec3 angular_velocity = Vec3::Zero();
  Vec3 force = Vec3::Zero();     ///< total force the particles exert on the wall at the last step
  double work = 0.0;             ///< work done by the wall on the particles so far, J
  double radial_velocity = 0.0;  ///< servo cylinder: rate of change of def.radius, m/s (< 0 closes in)
};

struct WorldDef {
  Vec3 gravity = Vec3(0.0, 0.0, -9.81);
  double time_step = 0.0;         ///< s; <= 0 picks a stable step automatically (see stableTimeStep)
  double time_step_safety = 0.2;  ///< fraction of the critical step used by "auto"
  /// Verlet skin, m. <= 0: automatic, chosen at each rebuild from the work it costs and saves, between
  /// 0.05 and 1.0 of the smallest sphere radius (starting at 0.2). The skin changes the work done, never
  /// the trajectory.
  double verlet_skin = 0.0;
  double max_overlap_ratio = 0.5;  ///< a sphere overlap beyond this fraction of the radius fails the run
  int threads = 1;                 ///< OpenMP threads for the force and integration loops
  /// Store the clumps in memory along a space-filling curve of their positions, once, when the world is
  /// first prepared (its first step or query), so that touching clumps sit close in memory and each
  /// thread's share is one compact region of the scene. Ids (the order of addClump) and every output keep
  /// the given numbering; only the last bits of the sums change. See World::sortClumps.
  bool sort_clumps = true;
};

struct StepStats {
  std::int64_t step = 0;
  int contacts = 0;                ///< sphere-sphere plus sphere-wall contacts in force
  double max_overlap_ratio = 0.0;  ///< largest overlap / smaller radius this step
  bool non_finite = false;         ///< a NaN or infinite value appeared
  int bad_clump = -1;              ///< clump with the non-finite value or largest overlap
  bool rebuilt_neighbours = false;
  bool excessive_overlap = false;  ///< max_overlap_ratio exceeded WorldDef::max_overlap_ratio
  int mastic_bonds = 0;            ///< sphere pairs held by a mastic bond (touching or not)
};

/// Wall-clock seconds spent in each stage of step(), summed since the world was made.
struct StageTimes {
  double integrate = 0.0;    ///< kicks, drift, member-sphere refresh
  double broad_phase = 0.0;  ///< neighbour-list rebuilds
  double contacts = 0.0;     ///< narrow phase and contact laws
  double reduce = 0.0;       ///< per-clump force sums, gravity, local damping, walls
  /// Neighbour-list rebuilds done by step() (not the first build, nor the one after loading a checkpoint),
  /// of which, by the first cause that applied:
  long long rebuilds = 0;
  long long rebuilds_for_clumps = 0;  ///< a clump moved or turned past half the skin
  long long rebuilds_for_walls =
      0;                            ///< a wall moved past half the skin (set through wall() or by its motion)
  long long rebuilds_for_skin = 0;  ///< idle pairs of a bed at rest paid for a thinner skin
  long long rebuilds_forced = 0;    ///< a clump set by hand (setPose) or the clumps sorted (sortClumps)
  /// Neighbour-list builds (the first one and those after a restart included) after which the threads
  /// took the clumps in slabs across the scene rather than by index, because index order put many
  /// touching clumps on different threads (docs/commands/run.md, "Threads").
  long long sorted_splits = 0;
};

struct EnergyReport {
  double kinetic_translational = 0.0, kinetic_rotational = 0.0, potential_gravity = 0.0, elastic = 0.0;
  double dissipated_damping = 0.0, dissipated_friction = 0.0, wall_work = 0.0;
  /// Parts of `elastic` and `dissipated_damping` held in / lost by mastic bonds (springs; dashpots and
  /// the energy a breaking bond still held).
  double mastic_elastic = 0.0, mastic_dissipated = 0.0;
  Vec3 momentum = Vec3::Zero();
  Vec3 angular_momentum = Vec3::Zero();  ///< about the world origin, spin plus orbital
  double total() const { return kinetic_translational + kinetic_rotational + potential_gravity + elastic; }
};

struct ContactInfo {
  ClumpId a = -1, b = -1;            ///< b = -1 - wall index for sphere-wall contacts
  int sphere_a = -1, sphere_b = -1;  ///< global member-sphere indices (sphere_b = -1 for walls)
  Vec3 point = Vec3::Zero();
  Vec3 force = Vec3::Zero();  ///< force on a (stone contact plus any mastic bond of the pair)
  double overlap = 0.0;
};

/// Binds OpenMP's threads for a team of `threads`, the calling thread included, one to each CPU the
/// process may run on (thread t to the t-th). For one thread it gives the calling thread back every CPU
/// the process had. It does nothing when OMP_PROC_BIND (even =false), OMP_PLACES, GOMP_CPU_AFFINITY or
/// KMP_AFFINITY is set (the user's affinity settings stand), and off Linux; with fewer CPUs than threads
/// it only unbinds the calling thread. The t-th CPU in the process's list may be a hyperthread sibling
/// of the (t-1)-th on machines that number them so; the 2-core CI VM has one thread per core. Unbound, a
/// 2-thread step of the N = 1,000 dense bed on that VM once ran slower than a 1-thread one (0.294
/// against 0.253 ms); bound, at the same moment, it ran in 0.142 ms. The binding outlives the call, so a
/// tool that embeds libdem decides whether its threads may be bound; the clumpkit commands and benchmarks
/// call it. Call it outside parallel regions. Returns true if it bound the threads.
bool bindThreads(int threads);

class World {
 public:
  explicit World(const WorldDef& def = {});
  ~World();
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;

  /// Each add validates its definition and throws Error saying what is wrong.
  MaterialId addMaterial(const MaterialDef& def);
  ShapeId addShape(const ClumpShapeDef& def);
  ClumpId addClump(const ClumpDef& def);
  WallId addWall(const WallDef& def);

  /// Advances one step: kick, drift, broad phase, narrow phase, forces, kick. Never throws.
  StepStats step();
  /// Advances up to `steps` steps, as many step() calls would, bit for bit, and returns the last one's
  /// stats; stops early after a step with a non-finite value or an excessive overlap. On threads, the steps
  /// between neighbour-list rebuilds run in one parallel region, without a fork and join each. Never
  /// throws; `steps` <= 0 runs none and returns the last step's stats.
  StepStats advance(int steps);

  /// The step in use (after "auto" resolution) and the stability estimate it is compared to.
  double timeStep() const;
  double stableTimeStep() const;
  double time() const;
  std::int64_t stepCount() const;

  int numClumps() const;
  int numSpheres() const;
  int numWalls() const;
  Vec3 position(ClumpId id) const;
  Quat orientation(ClumpId id) const;
  Vec3 velocity(ClumpId id) const;         ///< synchronised to time()
  Vec3 angularVelocity(ClumpId id) const;  ///< world frame, synchronised to time()
  Vec3 angularMomentum(ClumpId id) const;  ///< world frame, about the clump's centre of mass
  double mass(ClumpId id) const;
  Vec3 principalMoments(ClumpId id) const;
  Vec3 force(ClumpId id) const;  ///< total contact + gravity force at the last step
  /// World position and radius of member sphere `s` (0 <= s < numSpheres()) and the clump that owns it.
  Vec3 spherePosition(int s) const;
  double sphereRadius(int s) const;
  ClumpId sphereClump(int s) const;

  const WallState& wall(WallId id) const;
  WallState& wall(WallId id);  ///< applications may drive pose/velocity between steps
  /// Gives wall `id` a prescribed motion from the next step on (throws Error for an empty function); its
  /// pose and velocities then come from `pose` alone.
  void prescribeWallMotion(WallId id, WallPoseFunction pose);

  EnergyReport energy() const;
  std::vector<ContactInfo> contacts() const;

  /// Bit-for-bit checkpoint: a restarted world continues exactly like the uninterrupted one.
  /// loadCheckpoint expects a world built from the same scene (same materials, shapes, clumps and walls,
  /// in the same order) and throws Error when the checkpoint does not match it or is damaged.
  void saveCheckpoint(std::ostream& out) const;
  void loadCheckpoint(std::istream& in);

  /// Moves a clump (centre of mass, template-to-world orientation) or sets its velocities (world frame),
  /// e.g. to place stones or to stop a settled bed. Contacts are searched again at the next step.
  void setPose(ClumpId id, const Vec3& position, const Quat& orientation);
  void setVelocity(ClumpId id, const Vec3& velocity, const Vec3& angular_velocity);

  /// A constant external force (N, at the centre of mass) and torque (N m, world frame) added to gravity
  /// and the contacts at every step until changed; zero both to remove.
  void setExternalLoad(ClumpId id, const Vec3& force, const Vec3& torque);

  /// Replaces a material's mastic (same model, other constants or film thickness), for example a film
  /// that thickens as the voids it fills close. Validated like addMaterial; bonds keep their state, the
  /// neighbour lists are rebuilt at the next step (the search reaches the new gap) and, with an "auto"
  /// step, the time step is not re-estimated: it stays the one the first step chose. Between steps only.
  void setMastic(MaterialId id, const MasticDef& mastic);
  const MaterialDef& material(MaterialId id) const;

  /// Stores the clumps in memory again along a space-filling curve (Morton order of their centres in a
  /// cube around the scene), keeping their ids and contact histories; done at the start of the next step
  /// (a checkpoint written before it records the request). Worth calling when the scene has moved far
  /// from where it was sorted (a poured column that has settled). The order is a function of the
  /// positions alone, so a run that sorts at the same steps is the same on any number of threads, but the
  /// sums then add in a new order: the trajectory changes in its last bits from that step on.
  void sortClumps();

  /// Threads for the following steps (results do not depend on it).
  void setThreads(int threads);
  int threads() const;
  /// Bytes held by the world's state, neighbour lists and scratch arrays.
  std::size_t memoryBytes() const;
  const StageTimes& stageTimes() const;
  /// Number of sphere-sphere neighbour pairs in the current Verlet list (within the skin).
  int numNeighbourPairs() const;
  /// Skin of the current neighbour lists, m (before the first step, the one it will start with).
  double verletSkin() const;

  /// Opaque state, defined inside the library.
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace clumpkit::dem

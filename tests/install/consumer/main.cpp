// A separate project using the installed clumpkit libraries: it checks real values, so a broken install
// (missing symbols, wrong headers) fails here.
#include <clumpkit/clump/mass_properties.hpp>
#include <clumpkit/compact/gyratory.hpp>
#include <clumpkit/compact/mixture_config.hpp>
#include <clumpkit/dem/world.hpp>

#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  // Unit cube as 12 triangles: volume 1, centroid (0.5, 0.5, 0.5), I_xx = 1/6 per unit density.
  clumpkit::clump::Mesh cube;
  cube.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) cube.V.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  cube.F.resize(12, 3);
  cube.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5,
      3, 7, 5;
  const auto mp = clumpkit::clump::computeMassProperties(cube);
  if (std::abs(mp.volume - 1.0) > 1e-12 || std::abs(mp.inertia(0, 0) - 1.0 / 6.0) > 1e-12) {
    std::fprintf(stderr, "mass properties wrong: V=%g Ixx=%g\n", mp.volume, mp.inertia(0, 0));
    return 1;
  }
  // One sphere falling freely for 100 steps matches z = z0 - g t^2 / 2 (leapfrog is exact for constant g).
  clumpkit::dem::WorldDef def;
  def.time_step = 1e-3;
  clumpkit::dem::World world(def);
  const auto material = world.addMaterial({});
  clumpkit::dem::ClumpShapeDef shape;
  shape.spheres.push_back({clumpkit::dem::Vec3::Zero(), 0.01});
  const auto shape_id = world.addShape(shape);
  clumpkit::dem::ClumpDef clump;
  clump.shape = shape_id;
  clump.material = material;
  clump.position = clumpkit::dem::Vec3(0, 0, 1);
  world.addClump(clump);
  for (int i = 0; i < 100; ++i) world.step();
  const double t = world.time();
  const double expected = 1.0 - 0.5 * 9.81 * t * t;
  if (std::abs(world.position(0).z() - expected) > 1e-9) {
    std::fprintf(stderr, "free fall wrong: z=%.12g expected %.12g\n", world.position(0).z(), expected);
    return 1;
  }
  // The compaction layer: an installed mixture reads as the command line reads it, and the gyratory mould
  // stands at its internal angle once the tilt is eased in.
  if (argc > 1) {
    const auto mixture = clumpkit::compact::loadMixture(argv[1]);
    if (mixture.mould_diameter_mm != 100.0 || std::abs(mixture.volumetrics.gmm - 2.683) > 1e-12) {
      std::fprintf(stderr, "mixture read wrong: mould %g mm, Gmm %g\n", mixture.mould_diameter_mm,
                   mixture.volumetrics.gmm);
      return 1;
    }
  }
  clumpkit::compact::GyratoryMotion gyration;
  gyration.angle = 1.16 * M_PI / 180.0;
  const double tilt = std::acos(gyration.mouldPose(0.5, 0.05).normal.z());
  if (std::abs(tilt - gyration.angle) > 1e-9) {
    std::fprintf(stderr, "gyration wrong: tilt %.12g rad\n", tilt);
    return 1;
  }
  std::printf("consumer ok: V=%g z=%g\n", mp.volume, world.position(0).z());
  return 0;
}

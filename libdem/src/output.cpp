// SPDX-License-Identifier: BSD-3-Clause
// CSV outputs, atomic whole-file writes, .pvd collections and the run's output folder.
#include "clumpkit/dem/output.hpp"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace clumpkit::dem {

namespace fs = std::filesystem;

const char* const kEnergyCsvHeader =
    "step,time,kinetic_translational,kinetic_rotational,potential_gravity,elastic,dissipated_damping,"
    "dissipated_friction,wall_work,momentum_x,momentum_y,momentum_z,angular_momentum_x,angular_momentum_y,"
    "angular_momentum_z";
const char* const kTrajectoryCsvHeader = "step,time,id,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz";

namespace {

void appendNumber(std::string& out, double value) {
  char buffer[40];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general, 17);
  out.append(buffer, result.ptr);
}

void appendInteger(std::string& out, std::int64_t value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

std::FILE* openStream(const std::string& path, const char* mode) {
  std::FILE* file = std::fopen(path.c_str(), mode);
  if (!file) throw Error(path + ": cannot open for writing: " + std::strerror(errno));
  return file;
}

void writeAndFlush(std::FILE* file, const std::string& text, const std::string& path) {
  if (std::fwrite(text.data(), 1, text.size(), file) != text.size() || std::fflush(file) != 0)
    throw Error(path + ": write failed: " + std::strerror(errno));
}

/// Opens a streaming CSV. Fresh runs start it with the header; resumed runs keep its rows up to
/// `resume_step`.
std::FILE* openCsv(const std::string& path, const char* header, std::int64_t resume_step) {
  if (resume_step >= 0 && fs::exists(path)) {
    std::ifstream in(path, std::ios::binary);
    std::string line, kept;
    if (!std::getline(in, line) || line != header)
      throw Error(path + ": cannot resume: the file's header is not \"" + std::string(header) + "\"");
    kept = line + "\n";
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      std::int64_t step = 0;
      const auto parsed = std::from_chars(line.data(), line.data() + line.size(), step);
      // A row cut short by a kill has no newline; it is rewritten by the resumed run.
      if (parsed.ec != std::errc() || step > resume_step || in.eof()) break;
      kept += line + "\n";
    }
    writeFileAtomically(path, kept);
    return openStream(path, "ab");
  }
  std::FILE* file = openStream(path, "wb");
  writeAndFlush(file, std::string(header) + "\n", path);
  return file;
}

std::string frameName(const char* kind, std::int64_t step) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "vtu/%s_%010lld.vtu", kind, static_cast<long long>(step));
  return buffer;
}

std::string xmlAttribute(const std::string& line, const std::string& name) {
  const std::string key = " " + name + "=\"";  // the space keeps "step" from matching "timestep"
  const auto begin = line.find(key);
  if (begin == std::string::npos) return {};
  const auto end = line.find('"', begin + key.size());
  return end == std::string::npos ? std::string() : line.substr(begin + key.size(), end - begin - key.size());
}

}  // namespace

std::string formatNumber(double value) {
  std::string out;
  appendNumber(out, value);
  return out;
}

void writeFileAtomically(const std::string& path, const std::string& content) {
  const fs::path target(path);
  const fs::path temporary =
      target.parent_path() / ("." + target.filename().string() + ".tmp" + std::to_string(::getpid()));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(temporary.string() + ": cannot open for writing");
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.close();
    if (!out) {
      std::error_code ignored;
      fs::remove(temporary, ignored);
      throw Error(temporary.string() + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(temporary, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw Error(path + ": cannot replace: " + ec.message());
  }
}

std::string energyCsvRow(std::int64_t step, double time, const EnergyReport& e) {
  std::string row;
  row.reserve(400);
  appendInteger(row, step);
  const double values[] = {time,
                           e.kinetic_translational,
                           e.kinetic_rotational,
                           e.potential_gravity,
                           e.elastic,
                           e.dissipated_damping,
                           e.dissipated_friction,
                           e.wall_work,
                           e.momentum.x(),
                           e.momentum.y(),
                           e.momentum.z(),
                           e.angular_momentum.x(),
                           e.angular_momentum.y(),
                           e.angular_momentum.z()};
  for (double v : values) {
    row += ',';
    appendNumber(row, v);
  }
  return row;
}

std::string trajectoryCsvRows(const World& world) {
  std::string rows;
  const int n = world.numClumps();
  rows.reserve(static_cast<std::size_t>(n) * 360);
  const std::int64_t step = world.stepCount();
  const double time = world.time();
  for (ClumpId id = 0; id < n; ++id) {
    const Vec3 x = world.position(id), v = world.velocity(id), w = world.angularVelocity(id);
    const Quat q = world.orientation(id);
    appendInteger(rows, step);
    rows += ',';
    appendNumber(rows, time);
    rows += ',';
    appendInteger(rows, id);
    const double values[] = {x.x(), x.y(), x.z(), q.w(), q.x(), q.y(), q.z(),
                             v.x(), v.y(), v.z(), w.x(), w.y(), w.z()};
    for (double value : values) {
      rows += ',';
      appendNumber(rows, value);
    }
    rows += '\n';
  }
  return rows;
}

PvdCollection PvdCollection::read(const std::string& path) {
  PvdCollection collection(path);
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("<DataSet") == std::string::npos) continue;
    Frame frame;
    frame.file = xmlAttribute(line, "file");
    const std::string time = xmlAttribute(line, "timestep");
    const std::string step = xmlAttribute(line, "step");
    if (frame.file.empty() || time.empty() || step.empty())
      throw Error(path + ": cannot resume: unexpected DataSet line: " + line);
    frame.time = std::stod(time);
    frame.step = std::stoll(step);
    collection.frames_.push_back(frame);
  }
  return collection;
}

void PvdCollection::truncateAfter(std::int64_t step) {
  while (!frames_.empty() && frames_.back().step > step) frames_.pop_back();
}

std::string PvdCollection::xml() const {
  std::string out =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      "  <Collection>\n";
  for (const Frame& frame : frames_) {
    // "step" is ours (ParaView ignores unknown attributes); it lets a resumed run drop later frames.
    out += "    <DataSet timestep=\"" + formatNumber(frame.time) + "\" step=\"" + std::to_string(frame.step) +
           "\" group=\"\" part=\"0\" file=\"" + frame.file + "\"/>\n";
  }
  out += "  </Collection>\n</VTKFile>\n";
  return out;
}

void PvdCollection::write() const { writeFileAtomically(path_, xml()); }

OutputWriter::OutputWriter(const std::string& dir, const OutputOptions& options, std::int64_t resume_step)
    : dir_(dir),
      options_(options),
      particles_pvd_((fs::path(dir) / "particles.pvd").string()),
      walls_pvd_((fs::path(dir) / "walls.pvd").string()),
      contacts_pvd_((fs::path(dir) / "contacts.pvd").string()) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create the output folder: " + ec.message());
  try {
    if (options_.energy) energy_ = openCsv(energyPath(), kEnergyCsvHeader, resume_step);
    if (options_.trajectory) trajectory_ = openCsv(trajectoryPath(), kTrajectoryCsvHeader, resume_step);
    if (options_.vtu) {
      fs::create_directories(fs::path(dir) / "vtu", ec);
      if (ec) throw Error(dir + "/vtu: cannot create: " + ec.message());
      if (resume_step >= 0) {
        for (PvdCollection* pvd : {&particles_pvd_, &walls_pvd_, &contacts_pvd_}) {
          if (!fs::exists(pvd->path())) continue;
          *pvd = PvdCollection::read(pvd->path());
          pvd->truncateAfter(resume_step);
          pvd->write();
        }
      }
    }
  } catch (...) {
    if (energy_) std::fclose(energy_);
    if (trajectory_) std::fclose(trajectory_);
    throw;
  }
}

OutputWriter::~OutputWriter() {
  if (energy_) std::fclose(energy_);
  if (trajectory_) std::fclose(trajectory_);
}

std::string OutputWriter::energyPath() const { return (fs::path(dir_) / "energy.csv").string(); }
std::string OutputWriter::trajectoryPath() const { return (fs::path(dir_) / "trajectory.csv").string(); }

void OutputWriter::write(const World& world) { write(world, world.energy()); }

void OutputWriter::write(const World& world, const EnergyReport& energy) {
  const std::int64_t step = world.stepCount();
  if (energy_) writeAndFlush(energy_, energyCsvRow(step, world.time(), energy) + "\n", energyPath());
  if (trajectory_) writeAndFlush(trajectory_, trajectoryCsvRows(world), trajectoryPath());
  if (options_.vtu) {
    const fs::path dir(dir_);
    // Frames first, then the collection that names them: a kill in between leaves a valid .pvd.
    const std::string particles = frameName("particles", step);
    writeFileAtomically((dir / particles).string(), particlesVtu(world));
    particles_pvd_.add({world.time(), step, particles});
    particles_pvd_.write();
    const std::string contacts = frameName("contacts", step);
    writeFileAtomically((dir / contacts).string(), contactsVtu(world));
    contacts_pvd_.add({world.time(), step, contacts});
    contacts_pvd_.write();
    if (world.numWalls() > 0) {
      const std::string walls = frameName("walls", step);
      writeFileAtomically((dir / walls).string(), wallsVtu(world));
      walls_pvd_.add({world.time(), step, walls});
      walls_pvd_.write();
    }
  }
}

}  // namespace clumpkit::dem

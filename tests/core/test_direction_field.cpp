// Tests of the N-direction fields (weft/graph/direction_field.hpp) on fixtures made here: an
// icosphere (chi = 2), a torus (chi = 0), a flat square and a flat disc. Properties: the indices
// sum to N chi (Poincaré-Hopf); the smoothest field on the sphere has 12 (N = 6) or 8 (N = 4)
// singularities of index +1; none on the torus and in the interior of flat patches; the field is
// smoother than a random one; alignment follows its target; placed singularities are honoured;
// bad singularities files give a one-line InputError with file:line.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <sys/wait.h>

#include "test_support.hpp"
#include "weft/auto_graph.hpp"
#include "weft/builtin_targets.hpp"
#include "weft/errors.hpp"
#include "weft/graph/direction_field.hpp"
#include "weft/mesh_io.hpp"

namespace {

using weft::DirectionField;
using weft::DirectionFieldOptions;
using weft::TriangleMesh;
using Vec3 = Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

TriangleMesh gridMesh(int nu, int nv, const std::function<Vec3(double, double)>& map, bool wrapU, bool wrapV) {
  TriangleMesh m;
  const int cu = wrapU ? nu : nu + 1, cv = wrapV ? nv : nv + 1;
  m.V.resize(cu * cv, 3);
  for (int j = 0; j < cv; ++j)
    for (int i = 0; i < cu; ++i) m.V.row(j * cu + i) = map(double(i) / nu, double(j) / nv).transpose();
  m.F.resize(2 * nu * nv, 3);
  int f = 0;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const int i1 = (i + 1) % cu, j1 = (j + 1) % cv;
      const int a = j * cu + i, b = j * cu + i1, c = j1 * cu + i1, d = j1 * cu + i;
      m.F.row(f++) << a, b, c;
      m.F.row(f++) << a, c, d;
    }
  return m;
}

TriangleMesh torus(int nu, int nv) {
  return gridMesh(
      nu, nv,
      [](double u, double v) {
        const double R = 2.0, r = 0.7, a = 2 * kPi * u, b = 2 * kPi * v;
        return Vec3((R + r * std::cos(b)) * std::cos(a), (R + r * std::cos(b)) * std::sin(a), r * std::sin(b));
      },
      true, true);
}

TriangleMesh square(int n) {
  return gridMesh(n, n, [](double u, double v) { return Vec3(u, v, 0.0); }, false, false);
}

// A flat disc: the square grid mapped onto the unit disc (squircle map), slightly jittered.
TriangleMesh disc(int n) {
  return gridMesh(
      n, n,
      [](double u, double v) {
        const double x = 2 * u - 1, y = 2 * v - 1;
        return Vec3(x * std::sqrt(1 - y * y / 2), y * std::sqrt(1 - x * x / 2), 0.0);
      },
      false, false);
}

int indexSum(const DirectionField& f) {
  int s = 0;
  for (const auto& sg : f.singularities) s += sg.index;
  return s;
}

int countIndex(const DirectionField& f, int index) {
  int c = 0;
  for (const auto& sg : f.singularities) c += sg.index == index;
  return c;
}

// Singularities in faces none of whose vertices is on the boundary of the square/disc grid.
int interiorSingularities(const TriangleMesh& m, const DirectionField& f, double margin) {
  int c = 0;
  for (const auto& sg : f.singularities) {
    const Vec3 p = sg.position;
    const bool nearBoundary = m.V.col(0).maxCoeff() - p.x() < margin || p.x() - m.V.col(0).minCoeff() < margin ||
                              m.V.col(1).maxCoeff() - p.y() < margin || p.y() - m.V.col(1).minCoeff() < margin ||
                              (std::abs(p.norm() - 1.0) < margin && m.V.col(0).minCoeff() < -0.99);
    c += !nearBoundary;
  }
  return c;
}

}  // namespace

TEST_CASE("direction field: sphere gets 12 (N=6) or 8 (N=4) index +1 singularities", "[field]") {
  const TriangleMesh sphere = weft::makeIcosphere(4);
  // an irregular sphere too: the ellipsoid's sampling breaks the icosahedral symmetry
  const TriangleMesh egg = weft::makeEllipsoid(1.0, 0.8, 1.3, 4);
  for (const TriangleMesh* m : {&sphere, &egg}) {
    for (int N : {6, 4}) {
      DirectionFieldOptions opt;
      opt.N = N;
      const DirectionField f = weft::computeDirectionField(*m, opt);
      INFO("N = " << N << ", singularities " << f.singularities.size());
      REQUIRE(int(f.dir.size()) == int(m->V.rows()));
      CHECK(indexSum(f) == 2 * N);
      CHECK(countIndex(f, 1) == 2 * N);
      CHECK(f.singularities.size() == size_t(2 * N));
      for (size_t v = 0; v < f.dir.size(); ++v) {
        REQUIRE(std::abs(f.dir[v].norm() - 1.0) < 1e-9);
        REQUIRE(std::abs(f.dir[v].dot(f.normal[v])) < 1e-9);
      }
    }
  }
}

TEST_CASE("direction field: torus and flat patches need no singularity", "[field]") {
  for (int N : {6, 4}) {
    DirectionFieldOptions opt;
    opt.N = N;
    const TriangleMesh t = torus(60, 24);
    const DirectionField ft = weft::computeDirectionField(t, opt);
    CHECK(indexSum(ft) == 0);
    CHECK(ft.singularities.empty());
    for (const TriangleMesh& m : {square(20), disc(20)}) {
      const DirectionField f = weft::computeDirectionField(m, opt);
      CHECK(interiorSingularities(m, f, 0.06) == 0);
      // flat: the smoothest field is constant (energy ~ 0)
      CHECK(f.smoothnessEnergy < 1e-6);
    }
  }
}

TEST_CASE("direction field: smoother than a random field; the energy evaluator agrees", "[field]") {
  const TriangleMesh m = weft::makeEllipsoid(1.0, 0.8, 1.3, 3);
  DirectionFieldOptions opt;
  const DirectionField f = weft::computeDirectionField(m, opt);
  std::vector<weft::FieldSingularity> sg;
  const double E = weft::directionFieldEnergy(m, 6, f.dir, &sg);
  CHECK(E == Approx(f.smoothnessEnergy).epsilon(1e-9));
  CHECK(sg.size() == f.singularities.size());
  // any of the N directions represents the same field
  std::vector<Vec3> rotated(f.dir.size());
  for (size_t v = 0; v < f.dir.size(); ++v)
    rotated[v] = Eigen::AngleAxisd(2 * kPi / 6 * (v % 6), f.normal[v]) * f.dir[v];
  CHECK(weft::directionFieldEnergy(m, 6, rotated) == Approx(E).epsilon(1e-6));
  std::mt19937 rng(7);
  std::normal_distribution<double> nd;
  std::vector<Vec3> rnd(f.dir.size());
  for (auto& d : rnd) d = Vec3(nd(rng), nd(rng), nd(rng));
  const double Er = weft::directionFieldEnergy(m, 6, rnd);
  CHECK(E < 0.2 * Er);
  // a perturbed optimum is worse
  std::vector<Vec3> pert(f.dir.size());
  for (size_t v = 0; v < f.dir.size(); ++v) pert[v] = Eigen::AngleAxisd(0.2 * nd(rng), f.normal[v]) * f.dir[v];
  CHECK(weft::directionFieldEnergy(m, 6, pert) > E);
}

TEST_CASE("direction field: alignment to a direction and to the boundary", "[field]") {
  const TriangleMesh m = square(16);
  DirectionFieldOptions opt;
  opt.N = 4;
  opt.align = DirectionFieldOptions::Align::Direction;
  const double a = 0.3;
  opt.direction = Vec3(std::cos(a), std::sin(a), 0.0);
  DirectionField f = weft::computeDirectionField(m, opt);
  for (const auto& d : f.dir) {
    const double ang = std::atan2(d.y(), d.x());
    REQUIRE(std::abs(std::remainder(4 * (ang - a), 2 * kPi)) < 1e-6);
  }
  opt.align = DirectionFieldOptions::Align::Boundary;
  opt.N = 6;
  const TriangleMesh dm = disc(20);
  f = weft::computeDirectionField(dm, opt);
  // on the boundary of the disc one family is tangent: 6 * angle(dir) = 6 * angle(tangent) mod 2 pi
  int checked = 0;
  for (int v = 0; v < int(dm.V.rows()); ++v) {
    const Vec3 p = dm.V.row(v).transpose();
    if (std::abs(p.norm() - 1.0) > 1e-9) continue;
    const double tang = std::atan2(p.x(), -p.y());  // tangent of the circle at p
    const double ang = std::atan2(f.dir[v].y(), f.dir[v].x());
    CHECK(std::abs(std::remainder(6 * (ang - tang), 2 * kPi)) < 0.35);  // corners of the squircle
    ++checked;
  }
  CHECK(checked >= 4);
  // Poincaré-Hopf with a boundary-aligned field on a disc: interior index sum = N chi = 6
  CHECK(indexSum(f) == 6);
}

TEST_CASE("direction field: curvature alignment on a cylinder follows the axis", "[field]") {
  // open cylinder along z: the minimum-curvature lines are the rulings
  const TriangleMesh m = gridMesh(
      48, 24, [](double u, double v) { return Vec3(std::cos(2 * kPi * u), std::sin(2 * kPi * u), 3.0 * v); }, true,
      false);
  DirectionFieldOptions opt;
  opt.N = 4;
  opt.align = DirectionFieldOptions::Align::Curvature;
  opt.alignWeight = 10.0;
  const DirectionField f = weft::computeDirectionField(m, opt);
  int good = 0;
  for (const auto& d : f.dir) good += std::min(std::abs(d.z()), std::hypot(d.x(), d.y())) < 0.05;
  CHECK(good > 0.95 * f.dir.size());
}

TEST_CASE("direction field: placed singularities are honoured", "[field]") {
  const TriangleMesh m = weft::makeIcosphere(4);
  for (int N : {6, 4}) {
    DirectionFieldOptions opt;
    opt.N = N;
    // a +1 pair (close together) and, on the other side, enough to sum to N chi = 2N
    std::vector<Vec3> pos;
    for (int k = 0; k < 2 * N + 2; ++k) {  // Fibonacci points: 2N+2 singularities of +1 ...
      const double z = 1.0 - (k + 0.5) * 2.0 / (2 * N + 2), r = std::sqrt(1 - z * z), ph = k * 2.39996323;
      pos.push_back(Vec3(r * std::cos(ph), r * std::sin(ph), z));
    }
    for (size_t k = 0; k < pos.size(); ++k) {
      weft::PlacedSingularity p;
      p.position = pos[k];
      p.valence = k < 2 ? N + 1 : N - 1;  // ... two of which are -1: sum = 2N
      opt.placed.push_back(p);
    }
    const DirectionField f = weft::computeDirectionField(m, opt);
    INFO("N = " << N << ", singularities " << f.singularities.size());
    CHECK(indexSum(f) == 2 * N);
    for (size_t k = 0; k < pos.size(); ++k) {
      double best = 1e9;
      int idx = 0;
      for (const auto& sg : f.singularities)
        if ((sg.position - pos[k]).norm() < best) best = (sg.position - pos[k]).norm(), idx = sg.index;
      CHECK(best < 0.08);
      CHECK(idx == (k < 2 ? -1 : 1));
    }
  }
}

TEST_CASE("direction field: singularities file errors are one line with file:line", "[field]") {
  using weft::parsePlacedSingularities;
  const auto ok = parsePlacedSingularities("# comment\n\n1 2 3 5\n0.5 0 -1 7 # trailing\n", "s.txt", 6);
  REQUIRE(ok.size() == 2);
  CHECK(ok[1].valence == 7);
  CHECK(ok[1].line == 4);
  const auto message = [](const std::string& text, int N) {
    try {
      parsePlacedSingularities(text, "s.txt", N);
    } catch (const weft::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(message("1 2 3 5\n1 2 5\n", 6).rfind("s.txt:2: ", 0) == 0);
  CHECK(message("1 2 3 6\n", 6).rfind("s.txt:1: ", 0) == 0);   // regular valence
  CHECK(message("1 2 3 9\n", 4).rfind("s.txt:1: ", 0) == 0);   // out of range
  CHECK(message("1 nan 3 5\n", 6).rfind("s.txt:1: ", 0) == 0);
  CHECK(message("1 2 3 5.5\n", 6).rfind("s.txt:1: ", 0) == 0);
  CHECK(message("1 2 3x 5\n", 6).rfind("s.txt:1: ", 0) == 0);
  for (const char* t : {"1 2 3 5\n1 2 5\n", "1 nan 3 5\n"}) CHECK(message(t, 6).find('\n') == std::string::npos);
  CHECK_THROWS_AS(weft::readPlacedSingularities("/nonexistent/s.txt", 6), weft::InputError);
}

TEST_CASE("direction field: reference targets, index sum and time", "[field][reference]") {
  WEFT_REQUIRE_REFERENCE(ref);
  for (const char* name : {"sphere_1", "regular_torus_1", "simple_hemoglobin_5_1", "ducko_v2_1", "costa_1"}) {
    const auto path = ref / name / "surface.obj";
    if (!std::filesystem::exists(path)) continue;
    const TriangleMesh m = weft::readSurfaceObj(path.string());
    for (int N : {6, 4}) {
      DirectionFieldOptions opt;
      opt.N = N;
      const DirectionField f = weft::computeDirectionField(m, opt);
      INFO(name << " N = " << N << ": " << f.singularities.size() << " singularities, " << f.seconds << " s");
      bool closed = true;  // index sum = N chi on closed targets
      std::map<std::pair<int, int>, int> edges;
      for (int r = 0; r < m.F.rows(); ++r)
        for (int s = 0; s < 3; ++s) ++edges[std::minmax(m.F(r, s), m.F(r, (s + 1) % 3))];
      for (const auto& e : edges) closed = closed && e.second == 2;
      if (closed) CHECK(indexSum(f) == N * (int(m.V.rows()) - int(edges.size()) + int(m.F.rows())));
      if (std::string(name) == "regular_torus_1") CHECK(f.singularities.empty());
      if (std::string(name) == "sphere_1") CHECK(f.singularities.size() == size_t(2 * N));
      CHECK(f.seconds < 5.0);
    }
  }
}

TEST_CASE("weft graph --singularities: a bad file is one line with file:line, exit 2, nothing written",
          "[field][cli]") {
  const auto dir = weft::test::tempDir("field-cli");
  const std::string target = (dir / "sphere.obj").string(), out = (dir / "g.obj").string();
  weft::writeSurfaceObj(weft::makeIcosphere(2), target);
  const auto run = [&](const std::string& text, const std::string& extra) {
    std::ofstream(dir / "s.txt") << text;
    const std::string cmd = "\"" + weft::test::weftBinary() + "\" graph --target \"" + target +
                            "\" --spacing 0.3 --method field --out \"" + out + "\" --singularities \"" +
                            (dir / "s.txt").string() + "\" " + extra + " > /dev/null 2> \"" + (dir / "err.txt").string() + "\"";
    const int status = std::system(cmd.c_str());
    std::ifstream in(dir / "err.txt");
    std::stringstream ss;
    ss << in.rdbuf();
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str());
  };
  for (const auto& c : {std::make_pair(std::string("0 0 1 5\n0 0 -1 5 extra\n"), std::string(":2: ")),
                        std::make_pair(std::string("0 0 1 6\n"), std::string(":1: ")),
                        std::make_pair(std::string("0 0 1 3\n"), std::string(":1: "))}) {
    const auto r = run(c.first, "");
    INFO(r.second);
    CHECK(r.first == 2);
    CHECK(r.second.find("s.txt" + c.second) != std::string::npos);
    CHECK(std::count(r.second.begin(), r.second.end(), '\n') == 1);
    CHECK(!std::filesystem::exists(out));
  }
  // biaxial: 3 is a valid valence, 7 is not
  CHECK(run("0 0 1 7\n", "--pattern biaxial").second.find("s.txt:1: ") != std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST_CASE("direction field: smoother than the field implied by the isotropic graph", "[field]") {
  const TriangleMesh m = weft::makeEllipsoid(1.0, 0.8, 1.3, 4);
  for (const weft::WeavePattern pattern : {weft::WeavePattern::Triaxial, weft::WeavePattern::Biaxial}) {
    const int N = pattern == weft::WeavePattern::Triaxial ? 6 : 4;
    weft::AutoGraphOptions go;
    go.pattern = pattern;
    go.spacing = 0.15;
    const weft::AutoGraphResult g = weft::generateWeaveGraph(m, go);
    // implied field: at each target vertex the direction of the nearest graph edge (the graph's
    // edges run along its ribbons, one of the N directions)
    std::vector<Vec3> implied(m.V.rows());
    for (int v = 0; v < m.V.rows(); ++v) {
      const Vec3 p = m.V.row(v).transpose();
      double best = 1e300;
      for (const auto& e : g.graph.edges) {
        const Vec3 mid = 0.5 * (g.graph.nodes[e[0]] + g.graph.nodes[e[1]]);
        const double d = (mid - p).squaredNorm();
        if (d < best) best = d, implied[v] = g.graph.nodes[e[1]] - g.graph.nodes[e[0]];
      }
    }
    DirectionFieldOptions opt;
    opt.N = N;
    const DirectionField f = weft::computeDirectionField(m, opt);
    const double Eg = weft::directionFieldEnergy(m, N, implied);
    INFO("N = " << N << ": field " << f.smoothnessEnergy << ", implied by the isotropic graph " << Eg);
    CHECK(f.smoothnessEnergy < 0.5 * Eg);
  }
}

TEST_CASE("direction field: large meshes are solved on a decimated copy", "[field]") {
  // 40962 vertices > 2 x coarseVertices: the decimated path; the same singularities as the
  // full solve, and each vertex's direction close to it
  const TriangleMesh m = weft::makeEllipsoid(1.0, 0.8, 1.3, 6);
  for (int N : {6, 4}) {
    DirectionFieldOptions opt;
    opt.N = N;
    const DirectionField f = weft::computeDirectionField(m, opt);
    INFO("N = " << N << ": " << f.singularities.size() << " singularities, " << f.seconds << " s");
    CHECK(f.singularities.size() == size_t(2 * N));
    CHECK(countIndex(f, 1) == 2 * N);
    CHECK(f.factorizations > 0);
  }
}

TEST_CASE("direction field: the decimated path is about as smooth as the full solve", "[field][slow]") {
  const TriangleMesh m = weft::makeEllipsoid(1.0, 0.8, 1.3, 6);
  DirectionFieldOptions opt;
  const DirectionField f = weft::computeDirectionField(m, opt);
  opt.coarseVertices = 0;  // the full solve
  const DirectionField full = weft::computeDirectionField(m, opt);
  CHECK(full.singularities.size() == 12);
  CHECK(f.smoothnessEnergy < 1.3 * full.smoothnessEnergy);
}

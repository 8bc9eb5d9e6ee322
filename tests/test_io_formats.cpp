// test_io_formats.cpp: XYZ, OFF, PCD, LAS and LZF units; georeferenced precision; NaN points;
// atomic output and input protection; what conversions report as dropped.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <simfilter/error.hpp>
#include <simfilter/io.hpp>
#include <sstream>

#include "io/formats.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using namespace simfilter;

namespace {

using simfilter_test::slurp;
using simfilter_test::tmp;

void spit(const std::string& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

/// A 60 x 60 grid of 1 cm spacing around (5e5, 5e6, 100) with 1 mm bumps.
std::vector<double> geo[3];
PointCloud geo_cloud() {
  for (auto& v : geo) v.clear();
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      geo[0].push_back(500000.123456 + 0.01 * i);
      geo[1].push_back(5000000.654321 + 0.01 * j);
      geo[2].push_back(100.0 + 0.001 * std::sin(0.7 * i) * std::cos(1.3 * j));
    }
  PointCloud c = make_cloud(geo[0], geo[1], geo[2]);
  Attribute a;
  a.name = "intensity";
  a.type = ScalarType::UInt16;
  a.bytes.resize(c.size() * 2);
  for (std::size_t i = 0; i < c.size(); ++i) a.set(i, static_cast<double>(i % 65536));
  c.attributes.push_back(a);
  return c;
}

}  // namespace

TEST(Lzf, RoundTripsRandomAndRepetitiveData) {
  std::mt19937 rng(12345);  // seed printed on failure via SCOPED_TRACE below
  SCOPED_TRACE("seed 12345");
  for (std::size_t n : {0u, 1u, 2u, 3u, 31u, 32u, 33u, 1000u, 100000u}) {
    for (int kind = 0; kind < 3; ++kind) {
      std::vector<std::uint8_t> in(n);
      for (std::size_t i = 0; i < n; ++i)
        in[i] = kind == 0   ? static_cast<std::uint8_t>(rng())
                : kind == 1 ? static_cast<std::uint8_t>(i % 7)
                            : 0;
      const auto z = io::lzf_compress(in.data(), in.size());
      std::vector<std::uint8_t> out(n);
      std::string why;
      ASSERT_TRUE(io::lzf_decompress(z.data(), z.size(), out.data(), out.size(), &why))
          << n << " " << kind << " " << why;
      EXPECT_EQ(in, out) << "n " << n << " kind " << kind;
      if (kind > 0 && n >= 1000) {
        EXPECT_LT(z.size(), n / 10) << "repetitive data must compress";
      }
    }
  }
}

TEST(Lzf, DecodesAHandMadeStreamAndRejectsCorruption) {
  // "abcabcabcX": literal run "abc", back reference length 6 at distance 3, literal "X".
  const std::uint8_t z[] = {2, 'a', 'b', 'c', (4 << 5) | 0, 2, 0, 'X'};
  std::uint8_t out[10];
  ASSERT_TRUE(io::lzf_decompress(z, sizeof z, out, 10));
  EXPECT_EQ(std::string(reinterpret_cast<char*>(out), 10), "abcabcabcX");
  std::string why;
  const std::uint8_t bad_ref[] = {0, 'a', (1 << 5) | 0, 5};  // distance 6 before the start
  EXPECT_FALSE(io::lzf_decompress(bad_ref, sizeof bad_ref, out, 4, &why));
  EXPECT_NE(why.find("before the start"), std::string::npos) << why;
  const std::uint8_t short_lit[] = {5, 'a', 'b'};
  EXPECT_FALSE(io::lzf_decompress(short_lit, sizeof short_lit, out, 6, &why));
  EXPECT_NE(why.find("literal run past the end"), std::string::npos) << why;
  EXPECT_FALSE(io::lzf_decompress(z, sizeof z, out, 9, &why));  // declared size too small
}

TEST(Georeferenced, MillimetreFeaturesSurviveEveryFormat) {
  const PointCloud c = geo_cloud();
  // Float32 positions relative to the bbox centre keep far better than 1e-4 here.
  for (std::size_t i = 0; i < c.size(); ++i)
    for (int a = 0; a < 3; ++a) ASSERT_NEAR(c.absolute(i, a), geo[a][i], 1e-6);
  for (const char* name : {"g.ply", "g.xyz", "g.pcd", "g.las", "g.off", "g.obj", "g.csv"}) {
    SCOPED_TRACE(name);
    const std::string p = tmp(name);
    write_cloud(p, c);
    const PointCloud r = read_cloud(p);
    ASSERT_EQ(r.size(), c.size());
    double worst = 0;
    for (std::size_t i = 0; i < r.size(); ++i)
      for (int a = 0; a < 3; ++a)
        worst = std::max(worst, std::fabs(io::output_coord(r, i, a) - geo[a][i]));
    EXPECT_LT(worst, 1e-4);
    // The 1 mm bumps are still there: z spans about 2 mm.
    double zlo = 1e300, zhi = -1e300;
    for (std::size_t i = 0; i < r.size(); ++i) {
      zlo = std::min(zlo, io::output_coord(r, i, 2));
      zhi = std::max(zhi, io::output_coord(r, i, 2));
    }
    EXPECT_NEAR(zhi - zlo, 0.002, 1e-4);
    if (std::string(name) != "g.off" && std::string(name) != "g.obj") {
      const Attribute* in = r.find("intensity");
      ASSERT_NE(in, nullptr);
      for (std::size_t i = 0; i < r.size(); ++i)
        ASSERT_EQ(in->get(i), static_cast<double>(i % 65536));
    }
  }
}

TEST(Positions, MovedPointsWriteOriginPlusFloatUnmovedWriteSource) {
  PointCloud c = read_cloud([] {
    const std::string p = tmp("d.ply");
    spit(p,
         "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty "
         "double z\n"
         "end_header\n596648.123456789 243620.987654321 73.5\n596700.5 243700.25 80.125\n596738.9 "
         "243731.9 97.2\n");
    return p;
  }());
  ASSERT_NE(c.source, nullptr);
  EXPECT_EQ(io::output_coord(c, 0, 0), 596648.123456789);  // exact, not via float
  c.x[1] += 0.5f;
  EXPECT_EQ(io::output_coord(c, 1, 0), c.origin[0] + static_cast<double>(c.x[1]));
  EXPECT_EQ(io::output_coord(c, 1, 1), 243700.25);
  EXPECT_FALSE(io::positions_unchanged(c));
}

TEST(Xyz, SixColumnsCommasHeadersAndPtsCount) {
  const std::string p = tmp("a.xyz");
  spit(p, "# scan\n1 2 3 0 0 1\n4 5 6 0 1 0\n\n7 8 9 1 0 0\n");
  PointCloud c = read_cloud(p);
  ASSERT_EQ(c.size(), 3u);
  ASSERT_EQ(c.attributes.size(), 3u);
  EXPECT_EQ(c.attributes[0].name, "nx");
  EXPECT_EQ(c.attributes[2].name, "nz");
  EXPECT_EQ(c.attributes[1].get(1), 1.0);
  EXPECT_EQ(io::output_coord(c, 2, 2), 9.0);
  ASSERT_EQ(c.meta.comments.size(), 1u);
  EXPECT_EQ(c.meta.comments[0], "scan");

  const std::string q = tmp("b.csv");
  spit(q, "x,y,z,intensity,label\n1.5,2.5,3.5,10,1\n-1e-3,+2,NaN,11,2\n");
  PointCloud d = read_cloud(q);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d.attributes[0].name, "intensity");
  EXPECT_EQ(d.attributes[1].get(1), 2.0);
  EXPECT_EQ(d.count_invalid(), 1u);
  EXPECT_TRUE(std::isnan(io::output_coord(d, 1, 2)));
  const std::string q2 = tmp("b2.csv");
  write_cloud(q2, d);
  const std::string text = slurp(q2);
  EXPECT_EQ(text.substr(0, text.find('\n')), "x,y,z,intensity,label");
  PointCloud d2 = read_cloud(q2);
  EXPECT_EQ(io::output_coord(d2, 1, 0), -1e-3);
  EXPECT_TRUE(std::isnan(io::output_coord(d2, 1, 2)));

  const std::string r = tmp("c.pts");
  spit(r, "2\n1 2 3 100\n4 5 6 200\n");
  PointCloud e = read_cloud(r);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e.attributes[0].get(1), 200.0);
}

TEST(Off, FacesKeptAndCarriedToPly) {
  const std::string p = tmp("m.off");
  spit(p, "OFF\n# a comment\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 2 3\n");
  PointCloud c = read_cloud(p);
  ASSERT_EQ(c.size(), 4u);
  const auto* ex = dynamic_cast<const io::OffExtras*>(c.meta.extras.get());
  ASSERT_NE(ex, nullptr);
  ASSERT_EQ(ex->face_start.size(), 3u);
  EXPECT_EQ(ex->face_index[5], 3);
  const std::string q = tmp("m2.off");
  write_cloud(q, c);
  PointCloud d = read_cloud(q);
  const auto* ex2 = dynamic_cast<const io::OffExtras*>(d.meta.extras.get());
  ASSERT_NE(ex2, nullptr);
  EXPECT_EQ(ex2->face_index, ex->face_index);
  // OFF -> PLY -> OFF keeps the faces.
  const std::string ply = tmp("m.ply"), back = tmp("m3.off");
  write_cloud(ply, c);
  write_cloud(back, read_cloud(ply));
  const PointCloud again = read_cloud(back);
  const auto* ex3 = dynamic_cast<const io::OffExtras*>(again.meta.extras.get());
  ASSERT_NE(ex3, nullptr);
  EXPECT_EQ(ex3->face_index, ex->face_index);
  EXPECT_EQ(ex3->face_start, ex->face_start);
}

TEST(Off, NormalsColoursAndExtraColumnsPassThrough) {
  // COFF with alpha and a face: OFF -> OFF keeps every value, the keyword and the face.
  const std::string p = tmp("c.off"), q = tmp("c2.off");
  spit(p, "COFF\n3 1 0\n0 0 0 255 0 0 128\n1 0 0 0 255 0 255\n0 1 0.5 0 0 255 7\n3 0 1 2\n");
  const PointCloud c = read_cloud(p);
  const WriteReport same = write_cloud(q, c);
  EXPECT_TRUE(same.dropped.empty()) << same.dropped.front();
  EXPECT_EQ(slurp(q), slurp(p));
  // NCOFF -> PLY -> OFF: the normals and colours come back, in Geomview's order (normal first).
  const std::string nc = tmp("nc.off"), ply = tmp("nc.ply"), back = tmp("nc2.off");
  spit(nc, "NCOFF\n2 0 0\n0 0 0 0 0 1 1 0.5 0\n1 0 0 0 1 0 0.25 0 1\n");
  write_cloud(ply, read_cloud(nc));
  const WriteReport via_ply = write_cloud(back, read_cloud(ply));
  EXPECT_TRUE(via_ply.dropped.empty()) << via_ply.dropped.front();
  EXPECT_EQ(slurp(back), "CNOFF\n2 0 0\n0 0 0 0 0 1 1 0.5 0\n1 0 0 0 1 0 0.25 0 1\n");
  // A PLY's float normals, uchar colours and another attribute: OFF takes the first two and
  // names the third as dropped. The values read back exactly: OFF reads float64, and a float32
  // is written as its shortest text, which reads back as the same float32.
  const std::string pp = tmp("a.ply"), po = tmp("a.off");
  spit(pp,
       "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty "
       "float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar "
       "red\nproperty uchar green\nproperty uchar blue\nproperty ushort intensity\nend_header\n"
       "0 0 0 0.1 0.2 0.97 10 20 30 500\n1 2 3 -1 0 0 255 0 1 7\n");
  const PointCloud a = read_cloud(pp);
  const WriteReport to_off = write_cloud(po, a);
  ASSERT_EQ(to_off.dropped.size(), 1u);
  EXPECT_NE(to_off.dropped[0].find("(intensity)"), std::string::npos) << to_off.dropped[0];
  const PointCloud r = read_cloud(po);
  for (const char* nm : {"nx", "ny", "nz", "red", "green", "blue"}) {
    const Attribute* w = a.find(nm);
    const Attribute* got = r.find(nm);
    ASSERT_NE(got, nullptr) << nm;
    for (std::size_t i = 0; i < 2; ++i)
      EXPECT_EQ(static_cast<float>(got->get(i)), static_cast<float>(w->get(i))) << nm << i;
  }
  EXPECT_EQ(r.find("intensity"), nullptr);
  // Plain OFF with a column it cannot name (read as col3) keeps it when written as OFF.
  const std::string x = tmp("x.off"), x2 = tmp("x2.off");
  spit(x, "OFF\n2 0 0\n0 0 0 4.5\n1 1 1 -2\n");
  const PointCloud xc = read_cloud(x);
  ASSERT_NE(xc.find("col3"), nullptr);
  write_cloud(x2, xc);
  EXPECT_EQ(slurp(x2), slurp(x));
}

TEST(Obj, EveryLineKeptVerticesRewrittenFacesCarried) {
  // MeshLab's layout (a "vn" before each "v"), with the lines a mesh file carries besides.
  const std::string p = tmp("m.obj"), q = tmp("m2.obj");
  const std::string text =
      "# a comment\nmtllib m.mtl\no part\nvn 0 0 1\nv 0 0 0\nvn 0 0 1\nv 1 0 0  # trailing\n"
      "vn 0 0.6 0.8\nv 0 1 0.5\nvn 1 0 0\nv 1 1 0\nvt 0 0\ng side\nusemtl red\ns off\n"
      "f 1//1 2//2 3//3\nf -3/1 -2/1 -1/1\nl 1 4\n";
  spit(p, text);
  const PointCloud c = read_cloud(p);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c.meta.format, Format::Obj);
  ASSERT_NE(c.find("nz"), nullptr);
  EXPECT_EQ(c.find("nz")->get(2), 0.8);
  EXPECT_EQ(io::output_coord(c, 2, 2), 0.5);
  const auto* ex = dynamic_cast<const io::ObjExtras*>(c.meta.extras.get());
  ASSERT_NE(ex, nullptr);
  ASSERT_EQ(ex->faces(), 2u);
  // The second face counts back from the 4 vertices read: -3 is vertex 1 (0-based).
  const std::vector<std::int64_t> want = {0, 1, 2, 1, 2, 3};
  EXPECT_EQ(ex->face_index, want);
  // OBJ -> OBJ: every line back in its place, the vertex lines as the shortest text, and the
  // comment after a vertex's values back after them, blanks included.
  const WriteReport same = write_cloud(q, c);
  EXPECT_TRUE(same.dropped.empty()) << same.dropped.front();
  EXPECT_EQ(slurp(q), text);
  // The comment follows its vertex's new values; a normal's comment its normal's.
  const std::string cm = tmp("cm.obj"), cm2 = tmp("cm2.obj");
  spit(cm, "v 0.50 0 0#first\nvn 0 0 1\t# up\nv 1 2 3\nvn 0 1 0\n");
  PointCloud moved = read_cloud(cm);
  moved.x[0] = static_cast<float>(0.25 - moved.origin[0]);  // -0.5 from the box centre
  write_cloud(cm2, moved);
  EXPECT_EQ(slurp(cm2), "v 0.25 0 0#first\nvn 0 0 1\t# up\nv 1 2 3\nvn 0 1 0\n");
  // OBJ -> PLY -> OFF -> OBJ: positions, normals and faces survive; the other lines are named.
  const std::string ply = tmp("m.ply"), off = tmp("m.off"), back = tmp("m3.obj");
  const WriteReport to_ply = write_cloud(ply, c);
  std::string all;
  for (const auto& d : to_ply.dropped) all += d + "\n";
  EXPECT_NE(all.find("1 OBJ comment lines"), std::string::npos) << all;
  EXPECT_NE(all.find("7 OBJ lines besides vertices and faces"), std::string::npos) << all;
  EXPECT_NE(all.find("1 OBJ comments after vertex values"), std::string::npos) << all;
  write_cloud(off, read_cloud(ply));
  EXPECT_EQ(slurp(off),
            "NOFF\n4 2 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0.5 0 0.6 0.8\n"
            "1 1 0 1 0 0\n3 0 1 2\n3 1 2 3\n");
  write_cloud(back, read_cloud(off));
  EXPECT_EQ(slurp(back),
            "# OBJ written by simfilter: 4 vertices, 2 faces\nvn 0 0 1\nv 0 0 0\nvn 0 0 1\n"
            "v 1 0 0\nvn 0 0.6 0.8\nv 0 1 0.5\nvn 1 0 0\nv 1 1 0\nf 1 2 3\nf 2 3 4\n");
}

TEST(Obj, ColoursWeightsAndSharedNormals) {
  // "v x y z r g b" reads as a colour; a 4th value as the weight w.
  const std::string col = tmp("c.obj"), w = tmp("w.obj"), sh = tmp("s.obj");
  spit(col, "v 0 0 0 1 0.5 0\nv 1 0 0 0 0 1\n");
  const PointCloud c = read_cloud(col);
  ASSERT_NE(c.find("green"), nullptr);
  EXPECT_EQ(c.find("green")->get(0), 0.5);
  // Colour through PLY and back.
  const std::string ply = tmp("c.ply"), again = tmp("c2.obj");
  write_cloud(ply, c);
  write_cloud(again, read_cloud(ply));
  EXPECT_EQ(slurp(again),
            "# OBJ written by simfilter: 2 vertices, 0 faces\nv 0 0 0 1 0.5 0\n"
            "v 1 0 0 0 0 1\n");
  // 8-bit channels (a PLY's uchar colour) are written on OBJ's 0..1 scale.
  const std::string u8 = tmp("u8.ply"), u8obj = tmp("u8.obj");
  spit(u8,
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty "
       "float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
       "1 2 3 255 0 51\n");
  write_cloud(u8obj, read_cloud(u8));
  EXPECT_EQ(slurp(u8obj), "# OBJ written by simfilter: 1 vertices, 0 faces\nv 1 2 3 1 0 0.2\n");
  spit(w, "v 0 0 0 1\nv 1 0 0 0.5\n");
  const PointCloud wc = read_cloud(w);
  ASSERT_NE(wc.find("w"), nullptr);
  EXPECT_EQ(wc.find("w")->get(1), 0.5);
  // Normals shared by faces (fewer vn than v) stay text: no nx ny nz, the lines kept as they are.
  const std::string shared = "vn 0 0 1\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n";
  spit(sh, shared);
  const PointCloud s = read_cloud(sh);
  EXPECT_EQ(s.find("nx"), nullptr);
  const std::string s2 = tmp("s2.obj");
  write_cloud(s2, s);
  EXPECT_EQ(slurp(s2), shared);
  // As many normals as vertices, but a face corner names another normal than its vertex's:
  // shared by index after all, so they stay text too.
  const std::string crossed =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 -1\nvn 1 0 0\n"
      "f 1//2 2//2 3//3\n";
  spit(sh, crossed);
  EXPECT_EQ(read_cloud(sh).find("nx"), nullptr);
  write_cloud(s2, read_cloud(sh));
  EXPECT_EQ(slurp(s2), crossed);
  // A cloud with an attribute OBJ cannot hold: named as dropped.
  PointCloud extra = make_cloud({0.0, 1.0}, {0.0, 0.0}, {0.0, 0.0});
  Attribute a;
  a.name = "intensity";
  a.type = ScalarType::UInt16;
  a.bytes.resize(4);
  extra.attributes.push_back(a);
  const WriteReport r = write_cloud(tmp("e.obj"), extra);
  ASSERT_EQ(r.dropped.size(), 1u);
  EXPECT_NE(r.dropped[0].find("(intensity)"), std::string::npos) << r.dropped[0];
}

TEST(Pcd, EveryEncodingKeepsOrganizedNaNAndFieldLayout) {
  const std::string p = tmp("o.pcd");
  spit(p,
       "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb normal\nSIZE 4 4 "
       "4 4 2\n"
       "TYPE F F F F I\nCOUNT 1 1 1 1 3\nWIDTH 3\nHEIGHT 2\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS "
       "6\nDATA ascii\n"
       "0.1 0.2 0.3 4.2108e+06 1 2 3\nnan nan nan 0 0 0 0\n-0 1e-40 3.4028235e+38 1 -1 -2 -3\n"
       "1 1 1 2 32767 -32768 0\nnan nan nan 0 0 0 0\n5 5 5 3 4 5 6\n");
  PointCloud c = read_cloud(p);
  ASSERT_EQ(c.size(), 6u);
  EXPECT_EQ(c.count_invalid(), 2u);
  ASSERT_NE(c.find("normal_2"), nullptr);
  EXPECT_EQ(c.find("normal_1")->get(3), -32768.0);
  for (const char* enc : {"ascii", "binary", "binary_compressed"}) {
    SCOPED_TRACE(enc);
    const std::string q = tmp(std::string(enc) + ".pcd");
    WriteOptions wo;
    wo.encoding = enc;
    write_cloud(q, c, wo);
    const std::string text = slurp(q);
    EXPECT_NE(text.find("FIELDS x y z rgb normal\n"), std::string::npos);
    EXPECT_NE(text.find("COUNT 1 1 1 1 3\n"), std::string::npos);
    EXPECT_NE(text.find("WIDTH 3\nHEIGHT 2\nVIEWPOINT 1 2 3 1 0 0 0\n"), std::string::npos);
    PointCloud d = read_cloud(q);
    EXPECT_EQ(d.meta.encoding, enc);
    ASSERT_EQ(d.size(), 6u);
    EXPECT_EQ(d.count_invalid(), 2u);
    for (std::size_t i = 0; i < 6; ++i)
      for (int a = 0; a < 3; ++a) {
        const double u = io::output_coord(c, i, a), v = io::output_coord(d, i, a);
        if (std::isnan(u))
          EXPECT_TRUE(std::isnan(v));
        else
          EXPECT_EQ(std::memcmp(&u, &v, 8), 0) << i << " " << a;
      }
    for (std::size_t k = 0; k < c.attributes.size(); ++k)
      EXPECT_EQ(c.attributes[k].bytes, d.attributes[k].bytes);
  }
}

TEST(Las, NewFileFromPlyKeepsAttributesAsExtraBytes) {
  PointCloud c = geo_cloud();
  Attribute lab;
  lab.name = "label";
  lab.type = ScalarType::Int32;
  lab.bytes.resize(c.size() * 4);
  for (std::size_t i = 0; i < c.size(); ++i) lab.set(i, -static_cast<double>(i));
  c.attributes.push_back(lab);
  const std::string p = tmp("n.las");
  const WriteReport rep = write_cloud(p, c);
  bool said = false;
  for (const auto& d : rep.dropped) said = said || d.find("quantised") != std::string::npos;
  EXPECT_TRUE(said) << "a new LAS file must say its positions are quantised";
  PointCloud r = read_cloud(p);
  ASSERT_NE(r.find("label"), nullptr);
  EXPECT_EQ(r.find("label")->type, ScalarType::Int32);
  EXPECT_EQ(r.find("label")->get(77), -77.0);
  EXPECT_EQ(r.find("intensity")->get(77), 77.0);
  // Writing it again keeps the point records byte for byte.
  const std::string q = tmp("n2.las");
  write_cloud(q, r);
  EXPECT_EQ(slurp(p), slurp(q));
}

TEST(Las, FormatsZeroToTenRoundTripEveryField) {
  for (int fmt = 0; fmt <= 10; ++fmt) {
    SCOPED_TRACE("point format " + std::to_string(fmt));
    static const int kBase[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
    const int rec = kBase[fmt] + 2;  // two undescribed extra bytes
    const int n = 50;
    const int hs = fmt >= 6 ? 375 : 227;
    std::vector<std::uint8_t> f(static_cast<std::size_t>(hs + n * rec), 0);
    std::memcpy(f.data(), "LASF", 4);
    f[24] = 1;
    f[25] = fmt >= 6 ? 4 : 2;
    io::store_le<std::uint16_t>(f.data() + 94, static_cast<std::uint16_t>(hs));
    io::store_le<std::uint32_t>(f.data() + 96, static_cast<std::uint32_t>(hs));
    f[104] = static_cast<std::uint8_t>(fmt);
    io::store_le<std::uint16_t>(f.data() + 105, static_cast<std::uint16_t>(rec));
    if (fmt < 6)
      io::store_le<std::uint32_t>(f.data() + 107, n);
    else
      io::store_le<std::uint64_t>(f.data() + 247, n);
    for (int a = 0; a < 3; ++a) {
      io::store_le<double>(f.data() + 131 + 8 * a, 0.001);
      io::store_le<double>(f.data() + 155 + 8 * a, 1000.0 * (a + 1));
    }
    std::mt19937 rng(777 + fmt);
    for (int i = 0; i < n; ++i)
      for (int b = 0; b < rec; ++b) f[hs + i * rec + b] = static_cast<std::uint8_t>(rng());
    const std::string p = tmp("f" + std::to_string(fmt) + ".las");
    spit(p, std::string(f.begin(), f.end()));
    PointCloud c = read_cloud(p);
    ASSERT_EQ(c.size(), static_cast<std::size_t>(n));
    EXPECT_NE(c.find("classification"), nullptr);
    EXPECT_NE(c.find("extra_byte_1"), nullptr);
    if (fmt == 8 || fmt == 10) {
      EXPECT_NE(c.find("nir"), nullptr);
    }
    if (fmt == 4 || fmt == 5 || fmt == 9 || fmt == 10) {
      EXPECT_NE(c.find("z_t"), nullptr);
    }
    // Integer coordinates come back exactly.
    const std::int32_t x0 = io::load_le<std::int32_t>(f.data() + hs);
    EXPECT_EQ(io::output_coord(c, 0, 0), x0 * 0.001 + 1000.0);
    const std::string q = tmp("g" + std::to_string(fmt) + ".las");
    write_cloud(q, c);
    const std::string out = slurp(q);
    ASSERT_EQ(out.size(), f.size());
    EXPECT_EQ(out.substr(hs), std::string(f.begin() + hs, f.end()))
        << "point records must be byte-identical";
  }
}

TEST(Safety, NoOutputLeftOnErrorAndInputProtected) {
  const std::string dir = simfilter_test::temp_dir();
  PointCloud c = geo_cloud();
  c.x[5] = NAN;  // LAS cannot store NaN: the write fails after opening its temporary file
  const std::string out = (fs::path(dir) / "bad.las").string();
  EXPECT_THROW(write_cloud(out, c), IoError);
  EXPECT_FALSE(fs::exists(out));
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 0u) << "the temporary file must be removed too";

  const std::string in = (fs::path(dir) / "in.ply").string();
  write_cloud(in, geo_cloud());
  const std::string before = slurp(in);
  WriteOptions wo;
  wo.input_path = in;
  PointCloud r = read_cloud(in);
  EXPECT_THROW(write_cloud(in, r, wo), UsageError);
  EXPECT_EQ(slurp(in), before);
  wo.in_place = true;
  wo.encoding = "ascii";
  write_cloud(in, r, wo);
  EXPECT_NE(slurp(in), before);
  EXPECT_EQ(read_cloud(in).size(), r.size());
}

// An encoding the target format does not have is refused before anything is written, instead
// of being ignored; "ascii" names the only encoding of the text formats.
TEST(Safety, EncodingTheTargetLacksIsRefused) {
  const std::string dir = simfilter_test::temp_dir();
  const PointCloud c = geo_cloud();
  WriteOptions wo;
  for (const char* name : {"t.xyz", "t.off", "t.las"}) {
    SCOPED_TRACE(name);
    const std::string out = (fs::path(dir) / name).string();
    wo.encoding = "binary";
    EXPECT_THROW(write_cloud(out, c, wo), UsageError);
    wo.encoding = "ascii";
    if (std::string(name) == "t.las") {
      EXPECT_THROW(write_cloud(out, c, wo), UsageError);
    } else {
      write_cloud(out, c, wo);
      EXPECT_EQ(read_cloud(out).size(), c.size());
      fs::remove(out);
    }
    EXPECT_FALSE(fs::exists(out));
  }
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 0u) << "a refused write leaves no file";
}

TEST(Convert, ReportsWhatTheTargetDrops) {
  const std::string p = tmp("e.ply");
  spit(p,
       "ply\nformat ascii 1.0\ncomment hello\nobj_info scanner 7\nelement vertex 2\nproperty float "
       "x\n"
       "property float y\nproperty float z\nproperty uchar red\nelement range_grid 3\n"
       "property list uchar int vertex_indices\nend_header\n0 0 0 1\n1 1 1 2\n1 0\n0\n1 1\n");
  PointCloud c = read_cloud(p);
  const WriteReport to_xyz = write_cloud(tmp("e.xyz"), c);
  std::string all;
  for (const auto& d : to_xyz.dropped) all += d + "\n";
  EXPECT_NE(all.find("range_grid"), std::string::npos) << all;
  EXPECT_NE(all.find("obj_info"), std::string::npos) << all;
  const WriteReport to_off = write_cloud(tmp("e.off"), c);
  all.clear();
  for (const auto& d : to_off.dropped) all += d + "\n";
  EXPECT_NE(all.find("red"), std::string::npos) << all;
  const std::string e2 = tmp("e2.ply");
  const WriteReport to_ply = write_cloud(e2, c);
  EXPECT_TRUE(to_ply.dropped.empty());
  const std::string text = slurp(e2);
  EXPECT_NE(text.find("comment hello\nobj_info scanner 7\n"), std::string::npos);
  EXPECT_NE(text.find("element range_grid 3\nproperty list uchar int vertex_indices\n"),
            std::string::npos);
}

TEST(Empty, ZeroPointCloudRoundTripsInEveryFormat) {
  const PointCloud c = make_cloud({}, {}, {});
  for (const char* name : {"z.ply", "z.xyz", "z.pcd", "z.las", "z.off", "z.obj", "z.csv"}) {
    SCOPED_TRACE(name);
    const std::string p = tmp(name);
    write_cloud(p, c);
    EXPECT_EQ(read_cloud(p).size(), 0u);
  }
}

// PointCloud::put replaces an attribute of the same name where it stands, else appends.
TEST(PointCloudApi, PutReplacesInPlaceOrAppends) {
  PointCloud c;
  c.resize(2);
  for (const char* name : {"a", "b"}) {
    Attribute at;
    at.name = name;
    at.type = ScalarType::Float32;
    at.bytes.resize(2 * sizeof(float));
    c.put(std::move(at));
  }
  Attribute again;
  again.name = "a";
  again.type = ScalarType::UInt8;
  again.bytes = {7, 9};
  EXPECT_EQ(c.put(std::move(again)).get(1), 9.0);
  ASSERT_EQ(c.attributes.size(), 2u);
  EXPECT_EQ(c.attributes[0].name, "a");
  EXPECT_EQ(c.attributes[0].type, ScalarType::UInt8);
  EXPECT_EQ(c.attributes[1].name, "b");
}

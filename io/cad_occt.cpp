// io/cad.hpp on OpenCASCADE: the surface becomes a Geom_BSplineSurface, written as a face by the
// STEP translator (AP214) and as entity 128 by the IGES one; read back by their readers.
#include "io/cad.hpp"

#include <lsproj/errors.hpp>
#include <lsproj/version.hpp>

#include <APIHeaderSection_MakeHeader.hxx>
#include <BRepBuilderAPI_MakeFace.hxx>
#include <BRep_Tool.hxx>
#include <Geom_BSplineSurface.hxx>
#include <IFSelect_ReturnStatus.hxx>
#include <IGESControl_Controller.hxx>
#include <IGESControl_Reader.hxx>
#include <IGESControl_Writer.hxx>
#include <IGESData_GlobalSection.hxx>
#include <IGESData_IGESModel.hxx>
#include <Interface_Static.hxx>
#include <Message.hxx>
#include <Message_Messenger.hxx>
#include <Message_PrinterOStream.hxx>
#include <Precision.hxx>
#include <STEPControl_Reader.hxx>
#include <STEPControl_Writer.hxx>
#include <StepData_StepModel.hxx>
#include <TColStd_Array1OfInteger.hxx>
#include <TColStd_Array1OfReal.hxx>
#include <TColgp_Array2OfPnt.hxx>
#include <TCollection_HAsciiString.hxx>
#include <TopExp_Explorer.hxx>
#include <TopoDS.hxx>
#include <TopoDS_Face.hxx>

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <optional>
#include <sstream>

namespace lsproj::io {

namespace {

// OpenCASCADE's translators print their statistics to stdout: silenced once, for every call.
void quiet_translators() {
  static std::once_flag once;
  std::call_once(once, [] {
    Message::DefaultMessenger()->RemovePrinters(STANDARD_TYPE(Message_PrinterOStream));
    IGESControl_Controller::Init();
  });
}

// Distinct knots and their multiplicities, as OpenCASCADE takes them.
struct OcctKnots {
  explicit OcctKnots(const std::vector<double>& knots) {
    std::vector<double> v;
    std::vector<int> m;
    for (const double k : knots) {
      if (!v.empty() && k == v.back()) {
        ++m.back();
      } else {
        v.push_back(k);
        m.push_back(1);
      }
    }
    values.Resize(1, static_cast<int>(v.size()), false);
    mults.Resize(1, static_cast<int>(v.size()), false);
    for (std::size_t i = 0; i < v.size(); ++i) {
      values.SetValue(static_cast<int>(i) + 1, v[i]);
      mults.SetValue(static_cast<int>(i) + 1, m[i]);
    }
  }
  TColStd_Array1OfReal values{1, 1};
  TColStd_Array1OfInteger mults{1, 1};
};

Handle(Geom_BSplineSurface) to_occt(const BSplineSurface& s) {
  TColgp_Array2OfPnt poles(1, static_cast<int>(s.count_u), 1, static_cast<int>(s.count_v));
  for (std::size_t i = 0; i < s.count_u; ++i)
    for (std::size_t j = 0; j < s.count_v; ++j) {
      const Vec3& c = s.pole(i, j);
      poles.SetValue(static_cast<int>(i) + 1, static_cast<int>(j) + 1, gp_Pnt(c.x(), c.y(), c.z()));
    }
  const OcctKnots ku(s.knots_u), kv(s.knots_v);
  Handle(Geom_BSplineSurface) g =
      new Geom_BSplineSurface(poles, ku.values, kv.values, ku.mults, kv.mults, s.degree_u, s.degree_v);
  return g;
}

std::optional<std::tm> source_date() {
  const char* epoch = std::getenv("SOURCE_DATE_EPOCH");
  if (!epoch || !*epoch) return std::nullopt;
  char* end = nullptr;
  const long long t = std::strtoll(epoch, &end, 10);
  if (*end || t < 0) return std::nullopt;
  const std::time_t tt = static_cast<std::time_t>(t);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  return tm;
}

std::string format_time(const std::tm& tm, const char* format) {
  char text[64];
  std::strftime(text, sizeof text, format, &tm);
  return text;
}

Handle(TCollection_HAsciiString) ascii(const std::string& s) {
  return new TCollection_HAsciiString(s.c_str());
}

// The translator writes to a path only: a private temporary file, read back and removed.
std::string write_through_file(const std::function<bool(const std::string&)>& write, const char* suffix) {
  static std::atomic<unsigned> counter{0};
  const auto path = std::filesystem::temp_directory_path() /
                    ("lsproj-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + suffix);
  const bool ok = write(path.string());
  std::string text;
  if (ok) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream all;
    all << in.rdbuf();
    text = all.str();
  }
  std::error_code ignored;
  std::filesystem::remove(path, ignored);
  if (!ok || text.empty()) throw OutputError(path.string(), "OpenCASCADE could not write the STEP file");
  return text;
}

BSplineSurface from_occt(const Geom_BSplineSurface& g) {
  BSplineSurface s;
  s.degree_u = g.UDegree();
  s.degree_v = g.VDegree();
  s.count_u = static_cast<std::size_t>(g.NbUPoles());
  s.count_v = static_cast<std::size_t>(g.NbVPoles());
  for (int i = 1; i <= g.NbUKnots(); ++i)
    for (int m = 0; m < g.UMultiplicity(i); ++m) s.knots_u.push_back(g.UKnot(i));
  for (int i = 1; i <= g.NbVKnots(); ++i)
    for (int m = 0; m < g.VMultiplicity(i); ++m) s.knots_v.push_back(g.VKnot(i));
  for (int i = 1; i <= g.NbUPoles(); ++i)
    for (int j = 1; j <= g.NbVPoles(); ++j) {
      const gp_Pnt p = g.Pole(i, j);
      s.control.emplace_back(p.X(), p.Y(), p.Z());
    }
  return s;
}

}  // namespace

bool cad_available() {
  return true;
}

std::string step_text(const BSplineSurface& s, const std::string& name) {
  quiet_translators();
  STEPControl_Writer writer;
  Interface_Static::SetCVal("write.step.schema", "AP214IS");
  const BRepBuilderAPI_MakeFace face(to_occt(s), Precision::Confusion());
  if (!face.IsDone() || writer.Transfer(face.Face(), STEPControl_AsIs) != IFSelect_RetDone)
    throw OutputError(name, "OpenCASCADE could not make a STEP face of the surface");
  APIHeaderSection_MakeHeader header(writer.Model());
  header.SetName(ascii(name));
  header.SetOriginatingSystem(ascii(std::string("lsproj ") + LSPROJ_VERSION_STRING));
  if (const auto tm = source_date()) header.SetTimeStamp(ascii(format_time(*tm, "%Y-%m-%dT%H:%M:%S")));
  return write_through_file(
      [&](const std::string& path) { return writer.Write(path.c_str()) == IFSelect_RetDone; }, ".step");
}

std::string iges_text(const BSplineSurface& s, const std::string& name) {
  quiet_translators();
  IGESControl_Writer writer("MM", 0);
  if (!writer.AddGeom(to_occt(s)))
    throw OutputError(name, "OpenCASCADE could not make IGES entity 128 of the surface");
  writer.ComputeModel();
  IGESData_GlobalSection global = writer.Model()->GlobalSection();
  global.SetFileName(ascii(name));
  global.SetSystemId(ascii("lsproj"));
  global.SetInterfaceVersion(ascii(LSPROJ_VERSION_STRING));
  if (const auto tm = source_date()) {
    global.SetDate(ascii(format_time(*tm, "%Y%m%d.%H%M%S")));
    global.SetLastChangeDate(ascii(format_time(*tm, "%Y%m%d.%H%M%S")));
  }
  writer.Model()->SetGlobalSection(global);
  std::ostringstream out;
  if (!writer.Write(out)) throw OutputError(name, "OpenCASCADE could not write the IGES file");
  return out.str();
}

BSplineSurface read_cad_surface(const std::string& path) {
  quiet_translators();
  const std::string ext = std::filesystem::path(path).extension().string();
  TopoDS_Shape shape;
  if (ext == ".igs" || ext == ".iges" || ext == ".IGS" || ext == ".IGES") {
    IGESControl_Reader reader;
    if (reader.ReadFile(path.c_str()) != IFSelect_RetDone)
      throw InputError(path, "", "not a readable IGES file");
    reader.TransferRoots();
    shape = reader.OneShape();
  } else {
    STEPControl_Reader reader;
    if (reader.ReadFile(path.c_str()) != IFSelect_RetDone)
      throw InputError(path, "", "not a readable STEP file");
    reader.TransferRoots();
    shape = reader.OneShape();
  }
  for (TopExp_Explorer e(shape, TopAbs_FACE); e.More(); e.Next()) {
    const Handle(Geom_BSplineSurface) g =
        Handle(Geom_BSplineSurface)::DownCast(BRep_Tool::Surface(TopoDS::Face(e.Current())));
    if (!g.IsNull()) return from_occt(*g);
  }
  throw InputError(path, "", "no B-spline surface in the file");
}

}  // namespace lsproj::io

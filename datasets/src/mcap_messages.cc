// Little-endian plain CDR (XCDR1) for the ROS 2 messages of ros2_messages.h.
#include <bit>
#include <cstring>

#include "corral/datasets/ros2_messages.h"

namespace corral::ros2 {
namespace {

// Values are copied as the host stores them, which must be CDR_LE's order.
static_assert(std::endian::native == std::endian::little);

// The encapsulation header of little-endian plain CDR (OMG DDS-XTypes
// 7.6.3.1.2: CDR_LE).
constexpr uint8_t kCdrLe[4] = {0x00, 0x01, 0x00, 0x00};

class CdrWriter {
 public:
  CdrWriter() { bytes_.assign(kCdrLe, kCdrLe + 4); }
  template <typename T>
  void Put(T v) {
    Align(sizeof(T));
    const size_t at = bytes_.size();
    bytes_.resize(at + sizeof(T));
    std::memcpy(bytes_.data() + at, &v, sizeof(T));
  }
  void String(const std::string& s) {
    Put(static_cast<uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
  }
  void Bytes(const std::vector<uint8_t>& b) {
    Put(static_cast<uint32_t>(b.size()));
    bytes_.insert(bytes_.end(), b.begin(), b.end());
  }
  void Header(const ros2::Header& h) {
    Put(h.stamp.sec);
    Put(h.stamp.nanosec);
    String(h.frame_id);
  }
  std::vector<uint8_t> Take() { return std::move(bytes_); }

 private:
  // Alignment counts from the byte after the encapsulation header.
  void Align(size_t n) {
    while ((bytes_.size() - 4) % n) bytes_.push_back(0);
  }
  std::vector<uint8_t> bytes_;
};

class CdrReader {
 public:
  CdrReader(std::span<const uint8_t> b, std::string* error) : b_(b), error_(error) {
    if (b_.size() < 4 || b_[0] != 0x00 || b_[1] != 0x01) {
      Fail("encapsulation",
           b_.size() < 4 ? "fewer than 4 bytes" : "not little-endian plain CDR (0x00 0x01)");
    }
    at_ = 4;
  }
  template <typename T>
  bool Get(const char* field, T* v) {
    if (!ok_) return false;
    while ((at_ - 4) % sizeof(T)) ++at_;
    if (at_ + sizeof(T) > b_.size()) return Fail(field, "the message ends before it");
    std::memcpy(v, b_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  bool String(const char* field, std::string* s) {
    uint32_t n = 0;
    if (!Get(field, &n)) return false;
    if (n == 0) return Fail(field, "string length 0 (no terminating NUL)");
    if (n > b_.size() - at_) return Fail(field, "string runs past the message's end");
    s->assign(reinterpret_cast<const char*>(b_.data() + at_), n - 1);
    at_ += n;
    return true;
  }
  bool Bytes(const char* field, std::vector<uint8_t>* v) {
    uint32_t n = 0;
    if (!Get(field, &n)) return false;
    if (n > b_.size() - at_) return Fail(field, "sequence runs past the message's end");
    v->assign(b_.data() + at_, b_.data() + at_ + n);
    at_ += n;
    return true;
  }
  bool Doubles(const char* field, std::vector<double>* v) {
    uint32_t n = 0;
    if (!Get(field, &n)) return false;
    if (n > (b_.size() - at_) / 8) return Fail(field, "sequence runs past the message's end");
    v->resize(n);
    for (double& x : *v) Get(field, &x);
    return ok_;
  }
  bool Header(ros2::Header* h) {
    return Get("header.stamp.sec", &h->stamp.sec) &&
           Get("header.stamp.nanosec", &h->stamp.nanosec) &&
           String("header.frame_id", &h->frame_id);
  }
  bool ok() const { return ok_; }

 private:
  bool Fail(const char* field, const std::string& why) {
    if (ok_ && error_)
      *error_ = std::string(field) + " at byte " + std::to_string(at_) + ": " + why;
    ok_ = false;
    return false;
  }
  std::span<const uint8_t> b_;
  std::string* error_;
  size_t at_ = 0;
  bool ok_ = true;
};

const std::string kSeparator = std::string(80, '=') + "\n";

const char kHeaderDef[] =
    "# Standard metadata for higher-level stamped data types.\n"
    "builtin_interfaces/Time stamp\n"
    "string frame_id\n";
const char kTimeDef[] =
    "int32 sec\n"
    "uint32 nanosec\n";

std::string WithHeader(const std::string& main) {
  return main + kSeparator + "MSG: std_msgs/Header\n" + kHeaderDef + kSeparator +
         "MSG: builtin_interfaces/Time\n" + kTimeDef;
}

}  // namespace

Time ToTime(Nanoseconds t) {
  const int64_t ns = t.count();
  int64_t sec = ns / 1'000'000'000, rest = ns % 1'000'000'000;
  if (rest < 0) {
    rest += 1'000'000'000;
    --sec;
  }
  return Time{static_cast<int32_t>(sec), static_cast<uint32_t>(rest)};
}

Nanoseconds FromTime(const Time& t) {
  return Nanoseconds(int64_t{t.sec} * 1'000'000'000 + int64_t{t.nanosec});
}

std::string Definition(const CompressedImage&) {
  return WithHeader(
      "std_msgs/Header header\n"
      "string format\n"
      "uint8[] data\n");
}

std::string Definition(const Image&) {
  return WithHeader(
      "std_msgs/Header header\n"
      "uint32 height\n"
      "uint32 width\n"
      "string encoding\n"
      "uint8 is_bigendian\n"
      "uint32 step\n"
      "uint8[] data\n");
}

std::string Definition(const CameraInfo&) {
  return WithHeader(
             "std_msgs/Header header\n"
             "uint32 height\n"
             "uint32 width\n"
             "string distortion_model\n"
             "float64[] d\n"
             "float64[9] k\n"
             "float64[9] r\n"
             "float64[12] p\n"
             "uint32 binning_x\n"
             "uint32 binning_y\n"
             "RegionOfInterest roi\n") +
         kSeparator +
         "MSG: sensor_msgs/RegionOfInterest\n"
         "uint32 x_offset\n"
         "uint32 y_offset\n"
         "uint32 height\n"
         "uint32 width\n"
         "bool do_rectify\n";
}

std::string Definition(const PoseStamped&) {
  return WithHeader(
             "std_msgs/Header header\n"
             "Pose pose\n") +
         kSeparator +
         "MSG: geometry_msgs/Pose\n"
         "Point position\n"
         "Quaternion orientation\n" +
         kSeparator +
         "MSG: geometry_msgs/Point\n"
         "float64 x\n"
         "float64 y\n"
         "float64 z\n" +
         kSeparator +
         "MSG: geometry_msgs/Quaternion\n"
         "float64 x 0\n"
         "float64 y 0\n"
         "float64 z 0\n"
         "float64 w 1\n";
}

std::vector<uint8_t> Encode(const CompressedImage& m) {
  CdrWriter w;
  w.Header(m.header);
  w.String(m.format);
  w.Bytes(m.data);
  return w.Take();
}

std::vector<uint8_t> Encode(const Image& m) {
  CdrWriter w;
  w.Header(m.header);
  w.Put(m.height);
  w.Put(m.width);
  w.String(m.encoding);
  w.Put(m.is_bigendian);
  w.Put(m.step);
  w.Bytes(m.data);
  return w.Take();
}

std::vector<uint8_t> Encode(const CameraInfo& m) {
  CdrWriter w;
  w.Header(m.header);
  w.Put(m.height);
  w.Put(m.width);
  w.String(m.distortion_model);
  w.Put(static_cast<uint32_t>(m.d.size()));
  for (double x : m.d) w.Put(x);
  for (double x : m.k) w.Put(x);
  for (double x : m.r) w.Put(x);
  for (double x : m.p) w.Put(x);
  w.Put(m.binning_x);
  w.Put(m.binning_y);
  w.Put(m.roi.x_offset);
  w.Put(m.roi.y_offset);
  w.Put(m.roi.height);
  w.Put(m.roi.width);
  w.Put(static_cast<uint8_t>(m.roi.do_rectify));
  return w.Take();
}

std::vector<uint8_t> Encode(const PoseStamped& m) {
  CdrWriter w;
  w.Header(m.header);
  for (double x : m.position) w.Put(x);
  for (double x : m.orientation) w.Put(x);
  return w.Take();
}

bool Decode(std::span<const uint8_t> cdr, CompressedImage* m, std::string* error) {
  CdrReader r(cdr, error);
  return r.Header(&m->header) && r.String("format", &m->format) && r.Bytes("data", &m->data);
}

bool Decode(std::span<const uint8_t> cdr, Image* m, std::string* error) {
  CdrReader r(cdr, error);
  return r.Header(&m->header) && r.Get("height", &m->height) && r.Get("width", &m->width) &&
         r.String("encoding", &m->encoding) && r.Get("is_bigendian", &m->is_bigendian) &&
         r.Get("step", &m->step) && r.Bytes("data", &m->data);
}

bool Decode(std::span<const uint8_t> cdr, CameraInfo* m, std::string* error) {
  CdrReader r(cdr, error);
  if (!r.Header(&m->header) || !r.Get("height", &m->height) || !r.Get("width", &m->width) ||
      !r.String("distortion_model", &m->distortion_model) || !r.Doubles("d", &m->d)) {
    return false;
  }
  for (double& x : m->k) r.Get("k", &x);
  for (double& x : m->r) r.Get("r", &x);
  for (double& x : m->p) r.Get("p", &x);
  uint8_t rectify = 0;
  r.Get("binning_x", &m->binning_x);
  r.Get("binning_y", &m->binning_y);
  r.Get("roi.x_offset", &m->roi.x_offset);
  r.Get("roi.y_offset", &m->roi.y_offset);
  r.Get("roi.height", &m->roi.height);
  r.Get("roi.width", &m->roi.width);
  r.Get("roi.do_rectify", &rectify);
  m->roi.do_rectify = rectify != 0;
  return r.ok();
}

bool Decode(std::span<const uint8_t> cdr, PoseStamped* m, std::string* error) {
  CdrReader r(cdr, error);
  if (!r.Header(&m->header)) return false;
  for (double& x : m->position) r.Get("pose.position", &x);
  for (double& x : m->orientation) r.Get("pose.orientation", &x);
  return r.ok();
}

}  // namespace corral::ros2

// Cyclone DDS's own serializer for a ROS 2 type, for the tests that compare
// its bytes with an independent CDR implementation: Encode() writes a sample
// to a reader of the same participant and takes it back serialized (the
// bytes a remote reader receives, encapsulation header first); Decode()
// runs bytes through the type's deserializer, which refuses malformed input.
#pragma once

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "corral/net/ros2.h"

namespace corral::net::testing {

template <class T>
class CycloneCdr {
 public:
  // On `participant`, topic `ros_name`; nothing with *error when DDS refuses.
  static std::optional<CycloneCdr> Create(const Participant& participant,
                                          const std::string& ros_name, std::string* error) {
    auto w = ros2::Writer<T>::Create(participant, ros_name, ros2::Profile::kDefault, error);
    auto r = w ? ros2::Reader<T>::Create(participant, ros_name, ros2::Profile::kDefault, error)
               : std::nullopt;
    if (!r) return std::nullopt;
    return CycloneCdr(std::move(*w), std::move(*r));
  }

  // The sample's serialized bytes; empty on failure.
  std::vector<uint8_t> Encode(const T& sample) {
    std::vector<uint8_t> bytes;
    if (!writer_.Write(sample)) return bytes;
    struct ddsi_serdata* sd = nullptr;
    dds_sample_info_t info;
    if (dds_takecdr(reader_.get(), &sd, 1, &info, 0) != 1) return bytes;
    type_ = sd->type;
    bytes.resize(ddsi_serdata_size(sd));
    ddsi_serdata_to_ser(sd, 0, bytes.size(), bytes.data());
    ddsi_serdata_unref(sd);
    return bytes;
  }

  // `bytes` into *sample (zeroed first; free with dds_sample_free(...,
  // DDS_FREE_CONTENTS)); false when the deserializer refuses them.
  // Precondition: Encode() ran once (it learns the type).
  bool Decode(const std::vector<uint8_t>& bytes, T* sample) const {
    *sample = {};
    if (!type_) return false;
    ddsrt_iovec_t iov;
    iov.iov_base = const_cast<uint8_t*>(bytes.data());
    iov.iov_len = static_cast<ddsrt_iov_len_t>(bytes.size());
    struct ddsi_serdata* sd = ddsi_serdata_from_ser_iov(type_, SDK_DATA, 1, &iov, bytes.size());
    if (!sd) return false;
    const bool ok = ddsi_serdata_to_sample(sd, sample, nullptr, nullptr);
    ddsi_serdata_unref(sd);
    return ok;
  }

 private:
  CycloneCdr(ros2::Writer<T> w, ros2::Reader<T> r) : writer_(std::move(w)), reader_(std::move(r)) {}
  ros2::Writer<T> writer_;
  ros2::Reader<T> reader_;
  const struct ddsi_sertype* type_ = nullptr;
};

}  // namespace corral::net::testing

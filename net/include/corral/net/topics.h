// Typed topics, writers and readers over the idlc-generated C types of
// corral.idl: TopicTraits<T> names each type's descriptor, topic name and QoS
// preset, so Writer<corral_Observations> needs nothing more.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include <dds/dds.h>

#include "corral.h"
#include "corral/net/entity.h"
#include "corral/net/qos.h"

namespace corral::net {

template <class T>
struct TopicTraits;

#define CORRAL_NET_TOPIC(Type, topic_name, preset)                             \
  template <>                                                                  \
  struct TopicTraits<Type> {                                                   \
    static const dds_topic_descriptor_t* Descriptor() { return &Type##_desc; } \
    static constexpr const char* kName = topic_name;                           \
    static QosOptions Qos() { return preset(); }                               \
  }
CORRAL_NET_TOPIC(corral_Observations, "corral/observations", ObservationsQosOptions);
CORRAL_NET_TOPIC(corral_TeamEstimate, "corral/team_estimate", EstimateQosOptions);
CORRAL_NET_TOPIC(corral_RobotStatus, "corral/status", StatusQosOptions);
CORRAL_NET_TOPIC(corral_VelocityCommand, "corral/cmd_vel", CommandQosOptions);
CORRAL_NET_TOPIC(corral_WorldTruth, "corral/world_truth", WorldTruthQosOptions);
CORRAL_NET_TOPIC(corral_CameraImage, "corral/camera", CameraImageQosOptions);
#undef CORRAL_NET_TOPIC

template <class T>
class Topic {
 public:
  static std::optional<Topic> Create(const Participant& participant, std::string* error,
                                     const char* name = TopicTraits<T>::kName) {
    const dds_entity_t h =
        dds_create_topic(participant.get(), TopicTraits<T>::Descriptor(), name, nullptr, nullptr);
    if (h < 0) {
      if (error) *error = DdsError(std::string("creating topic ") + name, h);
      return std::nullopt;
    }
    return Topic(Entity(h));
  }
  dds_entity_t get() const { return entity_.get(); }

 private:
  explicit Topic(Entity entity) : entity_(std::move(entity)) {}
  Entity entity_;
};

template <class T>
class Writer {
 public:
  // With the topic's preset QoS unless `options` is given.
  static std::optional<Writer> Create(const Participant& participant, const Topic<T>& topic,
                                      std::string* error,
                                      const QosOptions& options = TopicTraits<T>::Qos()) {
    std::string why;
    if (!options.IsValid(&why)) {
      if (error) *error = std::string("writer of ") + TopicTraits<T>::kName + ": " + why;
      return std::nullopt;
    }
    const Qos qos = MakeQos(options);
    const dds_entity_t h = dds_create_writer(participant.get(), topic.get(), qos.get(), nullptr);
    if (h < 0) {
      if (error) *error = DdsError(std::string("creating writer of ") + TopicTraits<T>::kName, h);
      return std::nullopt;
    }
    return Writer(Entity(h));
  }

  // Publishes one sample (stamped with the current time as its source
  // timestamp, which lifespan counts from). False with *error on failure, e.g.
  // a reliable write that timed out on a full history.
  bool Write(const T& sample, std::string* error = nullptr) const {
    const dds_return_t ret = dds_write(entity_.get(), &sample);
    if (ret < 0) {
      if (error) *error = DdsError(std::string("writing ") + TopicTraits<T>::kName, ret);
      return false;
    }
    return true;
  }

  // Waits until every matched reliable reader acknowledged every sample
  // written; false on timeout or error.
  bool WaitForAcks(std::chrono::nanoseconds timeout) const {
    return dds_wait_for_acks(entity_.get(), timeout.count()) == DDS_RETCODE_OK;
  }

  // Readers currently matched (discovered, QoS-compatible); -1 on error.
  int MatchedReaders() const {
    dds_publication_matched_status_t status;
    if (dds_get_publication_matched_status(entity_.get(), &status) < 0) return -1;
    return static_cast<int>(status.current_count);
  }
  dds_entity_t get() const { return entity_.get(); }

 private:
  explicit Writer(Entity entity) : entity_(std::move(entity)) {}
  Entity entity_;
};

template <class T>
class Reader {
 public:
  static std::optional<Reader> Create(const Participant& participant, const Topic<T>& topic,
                                      std::string* error,
                                      const QosOptions& options = TopicTraits<T>::Qos()) {
    std::string why;
    if (!options.IsValid(&why)) {
      if (error) *error = std::string("reader of ") + TopicTraits<T>::kName + ": " + why;
      return std::nullopt;
    }
    const Qos qos = MakeQos(options);
    const dds_entity_t h = dds_create_reader(participant.get(), topic.get(), qos.get(), nullptr);
    if (h < 0) {
      if (error) *error = DdsError(std::string("creating reader of ") + TopicTraits<T>::kName, h);
      return std::nullopt;
    }
    Entity reader(h);
    // Triggers while the reader holds any sample (valid or a state change), for
    // WaitSet::Attach.
    const dds_entity_t c = dds_create_readcondition(h, DDS_ANY_STATE);
    if (c < 0) {
      if (error)
        *error = DdsError(std::string("creating read condition of ") + TopicTraits<T>::kName, c);
      return std::nullopt;
    }
    return Reader(std::move(reader), Entity(c));
  }

  // Takes up to `max` samples and calls on_sample(const T&, const
  // dds_sample_info_t&) for each; a sample is valid during its call only (it
  // is deserialised into the reader's own samples, whose sequences keep their
  // buffers from one take to the next instead of being allocated per take:
  // memory up to kBatch samples of the largest sizes taken). info.instance_state
  // is NOT_ALIVE_NO_WRITERS once the instance's (robot's) writer was lost, on
  // its unread samples or, when none is left, on a sample with
  // !info.valid_data that carries only the key (robot_id). Returns the number
  // taken, or -1 with *error.
  template <class F>
  int Take(F&& on_sample, int max = 16, std::string* error = nullptr) const {
    int total = 0;
    while (total < max) {
      void* samples[kBatch];
      for (int i = 0; i < kBatch; ++i) samples[i] = &samples_[i];
      dds_sample_info_t infos[kBatch];
      const int want = std::min(kBatch, max - total);
      const dds_return_t n = dds_take(entity_.get(), samples, infos, static_cast<size_t>(want),
                                      static_cast<uint32_t>(want));
      if (n < 0) {
        if (error) *error = DdsError(std::string("taking ") + TopicTraits<T>::kName, n);
        return -1;
      }
      for (int i = 0; i < n; ++i) on_sample(samples_[i], infos[i]);
      total += n;
      if (n < want) break;
    }
    return total;
  }

  // Writers currently matched; -1 on error.
  int MatchedWriters() const {
    dds_subscription_matched_status_t status;
    if (dds_get_subscription_matched_status(entity_.get(), &status) < 0) return -1;
    return static_cast<int>(status.current_count);
  }
  // Matched writers alive and not alive (lost their lease) now; resets the
  // status's change counters.
  dds_liveliness_changed_status_t Liveliness() const {
    dds_liveliness_changed_status_t status{};
    dds_get_liveliness_changed_status(entity_.get(), &status);
    return status;
  }
  // Instances (robots) that missed the requested deadline since the last call.
  dds_requested_deadline_missed_status_t DeadlineMissed() const {
    dds_requested_deadline_missed_status_t status{};
    dds_get_requested_deadline_missed_status(entity_.get(), &status);
    return status;
  }

  dds_entity_t get() const { return entity_.get(); }
  // For WaitSet::Attach: triggered while samples are waiting.
  dds_entity_t condition() const { return condition_.get(); }

 private:
  static constexpr int kBatch = 16;  // samples per dds_take
  // The samples Take deserialises into, zeroed at first; frees their contents.
  struct FreeSamples {
    void operator()(T* samples) const {
      for (int i = 0; i < kBatch; ++i) {
        dds_sample_free(&samples[i], TopicTraits<T>::Descriptor(), DDS_FREE_CONTENTS);
      }
      delete[] samples;
    }
  };
  Reader(Entity reader, Entity condition)
      : entity_(std::move(reader)), condition_(std::move(condition)), samples_(new T[kBatch]()) {}
  Entity entity_;
  Entity condition_;  // a child of entity_; declared after it, so deleted first
  std::unique_ptr<T[], FreeSamples> samples_;
};

}  // namespace corral::net

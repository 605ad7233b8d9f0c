// Move-only owners of Cyclone DDS entities (domain, participant, waitset, read
// condition): each dds_entity_t is deleted exactly once, by its owner.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <dds/dds.h>

namespace corral::net {

// "what: dds_strretcode(ret)" for error messages.
std::string DdsError(const std::string& what, dds_return_t ret);

// Converts a duration to DDS's int64 nanoseconds; non-positive means 0.
inline dds_duration_t ToDds(std::chrono::nanoseconds d) { return d.count() > 0 ? d.count() : 0; }

// Owns one dds_entity_t and dds_delete()s it on destruction. Deleting an
// entity deletes its children too (a participant its topics, readers and
// writers); an owner whose entity went that way deletes nothing harmful
// (Cyclone refuses the stale handle), but owners should still be destroyed
// children first.
class Entity {
 public:
  Entity() = default;
  // Takes ownership; precondition: handle > 0 (a created entity, not an error).
  explicit Entity(dds_entity_t handle);
  ~Entity() { Reset(); }
  Entity(Entity&& other) noexcept;
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t get() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  void Reset();

 private:
  dds_entity_t handle_ = 0;
};

// A DDS domain created with an explicit configuration (XML text or a file
// URI, as CYCLONEDDS_URI takes), so a process need not set that variable.
// One per domain id per process; it must outlive the participants on it.
class Domain {
 public:
  // Fails (nullopt, *error says why) on a bad id or configuration, or when the
  // domain already exists in this process.
  static std::optional<Domain> Create(uint32_t domain_id, const std::string& config,
                                      std::string* error);
  uint32_t id() const { return id_; }

 private:
  Domain(Entity entity, uint32_t id) : entity_(std::move(entity)), id_(id) {}
  Entity entity_;
  uint32_t id_ = 0;
};

class Participant {
 public:
  // On `domain_id`; uses the domain's configuration when Domain::Create made
  // it, else CYCLONEDDS_URI or Cyclone's defaults. `qos` (e.g. DDS Security's
  // properties) may be null.
  static std::optional<Participant> Create(uint32_t domain_id, std::string* error,
                                           const dds_qos_t* qos = nullptr);
  dds_entity_t get() const { return entity_.get(); }

 private:
  explicit Participant(Entity entity) : entity_(std::move(entity)) {}
  Entity entity_;
};

// Blocks until an attached condition triggers or a timeout passes.
class WaitSet {
 public:
  static std::optional<WaitSet> Create(const Participant& participant, std::string* error);

  // Attaches a reader, read condition or guard condition; Wait() reports
  // `token` when it triggers. False (with *error) on an invalid entity.
  bool Attach(dds_entity_t entity, dds_attach_t token, std::string* error);
  // The tokens of the triggered entities; empty after `timeout`.
  std::vector<dds_attach_t> Wait(std::chrono::nanoseconds timeout) const;
  dds_entity_t get() const { return entity_.get(); }

 private:
  explicit WaitSet(Entity entity) : entity_(std::move(entity)) {}
  Entity entity_;
};

}  // namespace corral::net

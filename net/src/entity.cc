// Owners of Cyclone DDS entities.
#include "corral/net/entity.h"

#include <cstdio>
#include <cstdlib>
#include <utility>

namespace corral::net {

std::string DdsError(const std::string& what, dds_return_t ret) {
  return what + ": " + dds_strretcode(ret);
}

Entity::Entity(dds_entity_t handle) : handle_(handle) {
  if (handle <= 0) {
    std::fprintf(stderr, "corral::net::Entity: handle %d is not an entity (an error code?)\n",
                 static_cast<int>(handle));
    std::abort();
  }
}

Entity::Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    Reset();
    handle_ = std::exchange(other.handle_, 0);
  }
  return *this;
}

void Entity::Reset() {
  // Fails harmlessly (ALREADY_DELETED) when a parent's deletion took it.
  if (handle_ > 0) dds_delete(handle_);
  handle_ = 0;
}

std::optional<Domain> Domain::Create(uint32_t domain_id, const std::string& config,
                                     std::string* error) {
  const dds_entity_t h = dds_create_domain(domain_id, config.c_str());
  if (h < 0) {
    if (error) *error = DdsError("creating DDS domain " + std::to_string(domain_id), h);
    return std::nullopt;
  }
  return Domain(Entity(h), domain_id);
}

std::optional<Participant> Participant::Create(uint32_t domain_id, std::string* error,
                                               const dds_qos_t* qos) {
  const dds_entity_t h = dds_create_participant(domain_id, qos, nullptr);
  if (h < 0) {
    if (error) *error = DdsError("creating participant on domain " + std::to_string(domain_id), h);
    return std::nullopt;
  }
  return Participant(Entity(h));
}

std::optional<WaitSet> WaitSet::Create(const Participant& participant, std::string* error) {
  const dds_entity_t h = dds_create_waitset(participant.get());
  if (h < 0) {
    if (error) *error = DdsError("creating waitset", h);
    return std::nullopt;
  }
  return WaitSet(Entity(h));
}

bool WaitSet::Attach(dds_entity_t entity, dds_attach_t token, std::string* error) {
  const dds_return_t ret = dds_waitset_attach(entity_.get(), entity, token);
  if (ret < 0) {
    if (error) *error = DdsError("attaching entity to waitset", ret);
    return false;
  }
  return true;
}

std::vector<dds_attach_t> WaitSet::Wait(std::chrono::nanoseconds timeout) const {
  dds_attach_t tokens[16];
  const dds_return_t n = dds_waitset_wait(entity_.get(), tokens, 16, ToDds(timeout));
  if (n <= 0) return {};
  return std::vector<dds_attach_t>(tokens, tokens + std::min<dds_return_t>(n, 16));
}

}  // namespace corral::net

// MCAP files (the format of rosbag2's default storage and of Foxglove),
// written and read from the format specification (mcap.dev/spec, version 0):
// magic, length-prefixed records, uncompressed chunks each followed by its
// message indexes, attachments, a summary (schemas, channels, statistics,
// chunk and attachment indexes, summary offsets) and the footer, with zlib's
// CRC-32 over chunks, attachments, the data section and the summary. And a
// recorded dataset (docs/design.md, Formats) exported to and imported from such a file
// with the ROS 2 topic map (docs/design.md, Formats; profile `ros2`, schemas
// `ros2msg`, messages `cdr`, see ros2_messages.h).
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "corral/datasets/dataset.h"

namespace corral {

struct McapSchema {
  uint16_t id = 0;
  std::string name;      // e.g. sensor_msgs/msg/Image
  std::string encoding;  // e.g. ros2msg
  std::string data;      // the definition
};

struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  // e.g. cdr
  std::map<std::string, std::string> metadata;
};

struct McapMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0;          // [ns]
  uint64_t publish_time = 0;      // [ns]
  std::span<const uint8_t> data;  // valid during the callback only
};

struct McapAttachment {
  uint64_t log_time = 0;     // [ns]
  uint64_t create_time = 0;  // [ns]
  std::string name;
  std::string media_type;
  std::vector<uint8_t> data;
};

struct McapStatistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t attachment_count = 0;
  uint32_t metadata_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time = 0;  // [ns]
  uint64_t message_end_time = 0;    // [ns]
  std::map<uint16_t, uint64_t> channel_message_counts;
};

// Writes an MCAP file into a hidden temporary file beside the target and
// renames it into place on Finish(); a writer destroyed without Finish()
// removes it, so a failed write leaves nothing behind. Schemas and channels
// go in the data section before the messages that use them; messages are
// gathered into chunks of about Options::chunk_size bytes.
class McapWriter {
 public:
  struct Options {
    std::string profile = "ros2";
    std::string library = "corral";
    uint64_t chunk_size = 1 << 20;  // [bytes] of records a chunk holds before it is closed
    bool IsValid(std::string* error) const;
  };

  // Fails when path exists (nothing is overwritten) or cannot be created.
  static std::optional<McapWriter> Create(const std::filesystem::path& path, const Options& options,
                                          std::string* error);
  McapWriter(McapWriter&& other) noexcept;
  McapWriter& operator=(McapWriter&&) = delete;
  ~McapWriter();

  // Ids are given in order from 1; a channel's schema id is one AddSchema
  // gave, or 0 for none (checked).
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic,
                      const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata = {});
  // channel_id: one AddChannel gave (checked). Each channel's messages get
  // sequence numbers 0, 1, ... in call order.
  void AddMessage(uint16_t channel_id, uint64_t log_time, uint64_t publish_time,
                  std::span<const uint8_t> data);
  // Closes the open chunk first: attachments lie between chunks.
  void AddAttachment(const McapAttachment& attachment);
  // Writes the last chunk, the data end, the summary and the footer, and
  // renames the file into place.
  bool Finish(std::string* error);

  const std::filesystem::path& temporary_path() const { return tmp_; }

 private:
  McapWriter(std::filesystem::path path, std::filesystem::path tmp, Options options)
      : path_(std::move(path)), tmp_(std::move(tmp)), options_(std::move(options)) {}
  void Write(const std::vector<uint8_t>& bytes);
  void CloseChunk();

  struct ChunkIndex {
    uint64_t start_time = 0, end_time = 0, offset = 0, length = 0;
    std::map<uint16_t, uint64_t> message_index_offsets;
    uint64_t message_index_length = 0, size = 0;
  };
  struct AttachmentIndex {
    uint64_t offset = 0, length = 0, log_time = 0, create_time = 0, data_size = 0;
    std::string name, media_type;
  };

  std::filesystem::path path_;
  std::filesystem::path tmp_;
  Options options_;
  std::ofstream file_;
  uint64_t offset_ = 0;    // bytes written
  uint32_t data_crc_ = 0;  // CRC-32 of every byte written
  std::vector<McapSchema> schemas_;
  std::vector<McapChannel> channels_;
  std::map<uint16_t, uint32_t> sequence_;
  McapStatistics statistics_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<AttachmentIndex> attachment_indexes_;
  // The open chunk: its records and, per channel, (log time, offset in them).
  std::vector<uint8_t> chunk_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_messages_;
  bool finished_ = false;
};

// What a reader meets, in file order: every callback is optional; one that
// returns false stops the reading with its error.
struct McapVisitor {
  std::function<bool(const McapSchema&, std::string* error)> schema;
  std::function<bool(const McapChannel&, std::string* error)> channel;
  std::function<bool(const McapMessage&, const McapChannel&, std::string* error)> message;
  std::function<bool(const McapAttachment&, std::string* error)> attachment;
  std::function<bool(const std::string& name, const std::map<std::string, std::string>& metadata,
                     std::string* error)>
      metadata;
};

// What a read found besides the records it handed to the visitor.
struct McapSummary {
  std::string profile;
  std::string library;
  std::optional<McapStatistics> statistics;  // the summary's, when it has one
  size_t chunks = 0;                         // in the data section
  size_t message_indexes = 0;                // in the data section
  size_t chunk_indexes = 0;                  // in the summary
  size_t attachment_indexes = 0;
  bool data_crc_checked = false;  // the data end held a CRC (not 0) and it matched
  bool summary_crc_checked = false;
};

// Reads a whole MCAP file once, chunk by chunk (memory bounded by the
// largest record), checking as it goes: both magics, every record's length,
// the CRCs of chunks, attachments, the data section and the summary (those
// that are not 0, which the specification allows), that every message names
// a known channel and every channel a known schema (or 0), that the
// footer points at a summary made of records, that every chunk index points
// at a chunk and that the statistics count the messages and chunks there are. On failure: false,
// with "FILE: RECORD at byte OFFSET: REASON" in error. Chunks must be uncompressed; zstd and lz4
// chunks are refused as such.
bool ReadMcap(const std::filesystem::path& path, const McapVisitor& visitor, McapSummary* summary,
              std::string* error);

// `corral dataset export DIR --mcap FILE`: per robot its frames as
// /robot<ID>/image_raw/compressed (CompressedImage "png", the PNG files'
// bytes unchanged), a CameraInfo on /robot<ID>/camera_info beside each
// (k and p from the focal lengths and principal point; a pinhole camera's d
// as "plumb_bob", other models as Kalibr's "<camera_model>-<distortion_model>"
// with d = the intrinsics before the focal lengths, then the distortion
// coefficients), and
// ground truth as /groundtruth/<entity> PoseStamped (frame_id "world",
// z = 0, the yaw as a quaternion about z); log and publish time = the header
// stamp [ns]. team.yaml, every sensor.yaml and the other top-level files go
// in attachments (corral/team.yaml, corral/robot<ID>/sensor.yaml,
// corral/files/<name>) so that ImportMcap restores the dataset without
// options. Written atomically; nothing is overwritten.
struct McapExportOptions {
  uint64_t chunk_size = 1 << 20;  // [bytes]
  // Called after each frame: (frames written, frames in all).
  std::function<void(size_t, size_t)> progress;
  bool IsValid(std::string* error) const;
};

struct McapTransferSummary {
  size_t frames = 0;
  size_t ground_truth = 0;  // samples
  uint64_t bytes = 0;       // of the file written or read
};

bool ExportMcap(const std::filesystem::path& dataset_dir, const std::filesystem::path& file,
                const McapExportOptions& options, McapTransferSummary* summary, std::string* error);

// `corral dataset import FILE --out DIR`: an MCAP recording (a rosbag2 one or
// an export's) into a dataset. One image topic per robot,
// /robot<ID>/image_raw (Image mono8, rgb8 or bgr8, written as PNG) or
// /robot<ID>/image_raw/compressed (CompressedImage, PNG bytes kept as they
// are, JPEG decoded and written as PNG); frames stamped by the header;
// optional /groundtruth/object and /groundtruth/robot<ID> PoseStamped
// (yaw from the quaternion). Each robot's sensor comes from
// `cameras` (by id), else `camera`, else the file's attachment, else its
// first CameraInfo when that is a plain pinhole one (Kalibr's
// pinhole-radtan from k and a "plumb_bob" d of k1 k2 p1 p2 with k3 = 0, or
// no distortion; T_BS identity, rate from the frames' stamps); the team from
// `team_yaml`, else the attachment. A topic's frames must come in
// increasing stamp order. Nothing is written on failure.
struct McapImportOptions {
  std::optional<std::string> team_yaml;          // the team file's text
  std::map<int, CameraSensor> cameras;           // by robot id
  std::optional<CameraSensor> camera;            // every other robot's
  std::function<void(size_t, size_t)> progress;  // (frames written, frames in all)
  bool IsValid(std::string* error) const;
};

bool ImportMcap(const std::filesystem::path& file, const std::filesystem::path& out_dir,
                const McapImportOptions& options, McapTransferSummary* summary, std::string* error);

}  // namespace corral

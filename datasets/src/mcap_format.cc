// The MCAP container: records, chunks, indexes, summary and footer
// (mcap.dev/spec), written and read.
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <set>

#include "corral/base/check.h"
#include "corral/datasets/mcap.h"

namespace corral {
namespace fs = std::filesystem;
namespace {

static_assert(std::endian::native == std::endian::little);  // MCAP is little-endian

constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// A footer record: opcode, length 20, summary_start, summary_offset_start, summary_crc.
constexpr size_t kFooterSize = 1 + 8 + 8 + 8 + 4;

std::string OpName(uint8_t op) {
  static const char* const kNames[] = {
      "",         "Header",        "Footer",        "Schema",     "Channel",         "Message",
      "Chunk",    "MessageIndex",  "ChunkIndex",    "Attachment", "AttachmentIndex", "Statistics",
      "Metadata", "MetadataIndex", "SummaryOffset", "DataEnd"};
  if (op >= 1 && op <= 0x0F) return kNames[op];
  char buf[32];
  std::snprintf(buf, sizeof(buf), "record (opcode 0x%02x)", op);
  return buf;
}

uint32_t Crc(uint32_t crc, std::span<const uint8_t> b) {
  return static_cast<uint32_t>(::crc32(crc, b.data(), static_cast<uInt>(b.size())));
}

std::string Hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", v);
  return buf;
}

// Little-endian serialization of the specification's field types.
class Out {
 public:
  template <typename T>
  Out& Put(T v) {
    const size_t at = b_.size();
    b_.resize(at + sizeof(T));
    std::memcpy(b_.data() + at, &v, sizeof(T));
    return *this;
  }
  Out& Str(const std::string& s) {
    Put(static_cast<uint32_t>(s.size()));
    b_.insert(b_.end(), s.begin(), s.end());
    return *this;
  }
  Out& Raw(std::span<const uint8_t> s) {
    b_.insert(b_.end(), s.begin(), s.end());
    return *this;
  }
  Out& StrMap(const std::map<std::string, std::string>& m) {
    Out inner;
    for (const auto& [k, v] : m) inner.Str(k).Str(v);
    Put(static_cast<uint32_t>(inner.b_.size()));
    return Raw(inner.b_);
  }
  std::vector<uint8_t>& bytes() { return b_; }

 private:
  std::vector<uint8_t> b_;
};

std::vector<uint8_t> Record(uint8_t op, Out& content) {
  Out r;
  r.Put(op).Put(static_cast<uint64_t>(content.bytes().size())).Raw(content.bytes());
  return std::move(r.bytes());
}

// Reads fields from one record's content; the first shortfall is kept.
class In {
 public:
  explicit In(std::span<const uint8_t> b) : b_(b) {}
  template <typename T>
  T Get(const char* field) {
    T v{};
    if (!Need(field, sizeof(T))) return v;
    std::memcpy(&v, b_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string Str(const char* field) {
    const uint32_t n = Get<uint32_t>(field);
    if (!Need(field, n)) return {};
    std::string s(reinterpret_cast<const char*>(b_.data() + at_), n);
    at_ += n;
    return s;
  }
  std::span<const uint8_t> Bytes(const char* field, uint64_t n) {
    if (!Need(field, n)) return {};
    const auto s = b_.subspan(at_, n);
    at_ += n;
    return s;
  }
  std::span<const uint8_t> Rest() { return Bytes("data", b_.size() - at_); }
  std::map<std::string, std::string> StrMap(const char* field) {
    std::map<std::string, std::string> m;
    In inner(Bytes(field, Get<uint32_t>(field)));
    while (ok_ && inner.ok_ && !inner.done()) {
      std::string k = inner.Str(field);
      m[k] = inner.Str(field);
    }
    if (!inner.ok_) Fail(field);
    return m;
  }
  template <typename K, typename V>
  std::map<K, V> Map(const char* field) {
    std::map<K, V> m;
    In inner(Bytes(field, Get<uint32_t>(field)));
    while (ok_ && inner.ok_ && !inner.done()) {
      const K k = inner.Get<K>(field);
      m[k] = inner.Get<V>(field);
    }
    if (!inner.ok_) Fail(field);
    return m;
  }
  size_t offset() const { return at_; }
  bool done() const { return at_ >= b_.size(); }
  bool ok() const { return ok_; }
  const std::string& failed_field() const { return field_; }

 private:
  bool Need(const char* field, uint64_t n) {
    if (!ok_) return false;
    if (n > b_.size() - at_) return Fail(field);
    return true;
  }
  bool Fail(const char* field) {
    if (ok_) field_ = field;
    ok_ = false;
    return false;
  }
  std::span<const uint8_t> b_;
  size_t at_ = 0;
  bool ok_ = true;
  std::string field_;
};

}  // namespace

bool McapWriter::Options::IsValid(std::string* error) const {
  if (chunk_size == 0 || chunk_size > (uint64_t{1} << 32)) {
    if (error) *error = "chunk_size must be 1 byte to 4 GiB";
    return false;
  }
  return true;
}

std::optional<McapWriter> McapWriter::Create(const fs::path& path, const Options& options,
                                             std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return std::nullopt;
  };
  std::string why;
  if (!options.IsValid(&why)) return fail(why);
  const fs::path target = fs::absolute(path);
  if (target.filename().empty()) return fail(path.string() + ": not a file name");
  if (fs::exists(target)) return fail(target.string() + ": exists; it is never overwritten");
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  // Hidden, beside the target (same file system, so the rename is atomic),
  // named for this process so that concurrent writers never share one.
  const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".partial-" +
                                               std::to_string(::getpid()));
  McapWriter w(target, tmp, options);
  w.file_.open(tmp, std::ios::binary | std::ios::trunc);
  if (!w.file_) return fail(tmp.string() + ": cannot be created");
  w.Write(std::vector<uint8_t>(kMagic, kMagic + 8));
  Out header;
  header.Str(options.profile).Str(options.library);
  w.Write(Record(kHeader, header));
  return w;
}

McapWriter::McapWriter(McapWriter&& o) noexcept
    : path_(std::move(o.path_)),
      tmp_(std::move(o.tmp_)),
      options_(std::move(o.options_)),
      file_(std::move(o.file_)),
      offset_(o.offset_),
      data_crc_(o.data_crc_),
      schemas_(std::move(o.schemas_)),
      channels_(std::move(o.channels_)),
      sequence_(std::move(o.sequence_)),
      statistics_(std::move(o.statistics_)),
      chunk_indexes_(std::move(o.chunk_indexes_)),
      attachment_indexes_(std::move(o.attachment_indexes_)),
      chunk_(std::move(o.chunk_)),
      chunk_start_(o.chunk_start_),
      chunk_end_(o.chunk_end_),
      chunk_messages_(std::move(o.chunk_messages_)),
      finished_(o.finished_) {
  o.finished_ = true;  // the moved-from writer owns no file to remove
}

McapWriter::~McapWriter() {
  if (finished_) return;
  file_.close();
  std::error_code ec;
  fs::remove(tmp_, ec);
}

void McapWriter::Write(const std::vector<uint8_t>& bytes) {
  file_.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  data_crc_ = Crc(data_crc_, bytes);
  offset_ += bytes.size();
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::string& data) {
  McapSchema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};
  Out c;
  c.Put(s.id).Str(name).Str(encoding).Str(data);
  Write(Record(kSchema, c));
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

uint16_t McapWriter::AddChannel(uint16_t schema_id, const std::string& topic,
                                const std::string& message_encoding,
                                const std::map<std::string, std::string>& metadata) {
  CORRAL_CHECK(schema_id <= schemas_.size(), "McapWriter::AddChannel: unknown schema id");
  McapChannel ch{static_cast<uint16_t>(channels_.size() + 1), schema_id, topic, message_encoding,
                 metadata};
  Out c;
  c.Put(ch.id).Put(schema_id).Str(topic).Str(message_encoding).StrMap(metadata);
  Write(Record(kChannel, c));
  channels_.push_back(std::move(ch));
  return channels_.back().id;
}

void McapWriter::AddMessage(uint16_t channel_id, uint64_t log_time, uint64_t publish_time,
                            std::span<const uint8_t> data) {
  CORRAL_CHECK(channel_id >= 1 && channel_id <= channels_.size(),
               "McapWriter::AddMessage: unknown channel id");
  if (chunk_.empty()) {
    chunk_start_ = chunk_end_ = log_time;
  } else {
    chunk_start_ = std::min(chunk_start_, log_time);
    chunk_end_ = std::max(chunk_end_, log_time);
  }
  if (statistics_.message_count == 0) {
    statistics_.message_start_time = statistics_.message_end_time = log_time;
  } else {
    statistics_.message_start_time = std::min(statistics_.message_start_time, log_time);
    statistics_.message_end_time = std::max(statistics_.message_end_time, log_time);
  }
  ++statistics_.message_count;
  ++statistics_.channel_message_counts[channel_id];
  chunk_messages_[channel_id].emplace_back(log_time, chunk_.size());
  Out c;
  c.Put(channel_id).Put(sequence_[channel_id]++).Put(log_time).Put(publish_time).Raw(data);
  const std::vector<uint8_t> r = Record(kMessage, c);
  chunk_.insert(chunk_.end(), r.begin(), r.end());
  if (chunk_.size() >= options_.chunk_size) CloseChunk();
}

void McapWriter::CloseChunk() {
  if (chunk_.empty()) return;
  ChunkIndex index;
  index.start_time = chunk_start_;
  index.end_time = chunk_end_;
  index.offset = offset_;
  index.size = chunk_.size();
  Out c;
  c.Put(chunk_start_).Put(chunk_end_).Put(static_cast<uint64_t>(chunk_.size()));
  c.Put(Crc(0, chunk_)).Str("").Put(static_cast<uint64_t>(chunk_.size())).Raw(chunk_);
  Write(Record(kChunk, c));
  index.length = offset_ - index.offset;
  const uint64_t indexes_start = offset_;
  for (auto& [channel, entries] : chunk_messages_) {
    std::stable_sort(entries.begin(), entries.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    Out m;
    m.Put(channel).Put(static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) m.Put(time).Put(at);
    index.message_index_offsets[channel] = offset_;
    Write(Record(kMessageIndex, m));
  }
  index.message_index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(std::move(index));
  ++statistics_.chunk_count;
  chunk_.clear();
  chunk_messages_.clear();
}

void McapWriter::AddAttachment(const McapAttachment& a) {
  CloseChunk();
  Out c;
  c.Put(a.log_time).Put(a.create_time).Str(a.name).Str(a.media_type);
  c.Put(static_cast<uint64_t>(a.data.size())).Raw(a.data);
  c.Put(Crc(0, c.bytes()));  // of the preceding fields
  AttachmentIndex index{offset_, 0, a.log_time, a.create_time, a.data.size(), a.name, a.media_type};
  Write(Record(kAttachment, c));
  index.length = offset_ - index.offset;
  attachment_indexes_.push_back(std::move(index));
  ++statistics_.attachment_count;
}

bool McapWriter::Finish(std::string* error) {
  CloseChunk();
  Out end;
  end.Put(data_crc_);  // of every byte before this record
  Write(Record(kDataEnd, end));

  const uint64_t summary_start = offset_;
  std::vector<uint8_t> summary;
  Out offsets;
  // One group per record type, each with its Summary Offset record.
  auto group = [&](uint8_t op, const std::vector<std::vector<uint8_t>>& records) {
    if (records.empty()) return;
    const uint64_t start = summary_start + summary.size();
    for (const auto& r : records) summary.insert(summary.end(), r.begin(), r.end());
    Out o;
    o.Put(op).Put(start).Put(summary_start + summary.size() - start);
    const std::vector<uint8_t> r = Record(kSummaryOffset, o);
    offsets.Raw(r);
  };
  std::vector<std::vector<uint8_t>> records;
  for (const McapSchema& s : schemas_) {
    Out c;
    c.Put(s.id).Str(s.name).Str(s.encoding).Str(s.data);
    records.push_back(Record(kSchema, c));
  }
  group(kSchema, records);
  records.clear();
  for (const McapChannel& ch : channels_) {
    Out c;
    c.Put(ch.id).Put(ch.schema_id).Str(ch.topic).Str(ch.message_encoding).StrMap(ch.metadata);
    records.push_back(Record(kChannel, c));
  }
  group(kChannel, records);
  records.clear();
  statistics_.schema_count = static_cast<uint16_t>(schemas_.size());
  statistics_.channel_count = static_cast<uint32_t>(channels_.size());
  {
    const McapStatistics& s = statistics_;
    Out c;
    c.Put(s.message_count).Put(s.schema_count).Put(s.channel_count).Put(s.attachment_count);
    c.Put(s.metadata_count).Put(s.chunk_count).Put(s.message_start_time).Put(s.message_end_time);
    Out counts;
    for (const auto& [channel, n] : s.channel_message_counts) counts.Put(channel).Put(n);
    c.Put(static_cast<uint32_t>(counts.bytes().size())).Raw(counts.bytes());
    records.push_back(Record(kStatistics, c));
  }
  group(kStatistics, records);
  records.clear();
  for (const ChunkIndex& i : chunk_indexes_) {
    Out c;
    c.Put(i.start_time).Put(i.end_time).Put(i.offset).Put(i.length);
    Out offsets_map;
    for (const auto& [channel, at] : i.message_index_offsets) offsets_map.Put(channel).Put(at);
    c.Put(static_cast<uint32_t>(offsets_map.bytes().size())).Raw(offsets_map.bytes());
    c.Put(i.message_index_length).Str("").Put(i.size).Put(i.size);
    records.push_back(Record(kChunkIndex, c));
  }
  group(kChunkIndex, records);
  records.clear();
  for (const AttachmentIndex& i : attachment_indexes_) {
    Out c;
    c.Put(i.offset).Put(i.length).Put(i.log_time).Put(i.create_time).Put(i.data_size);
    c.Str(i.name).Str(i.media_type);
    records.push_back(Record(kAttachmentIndex, c));
  }
  group(kAttachmentIndex, records);

  const uint64_t summary_offset_start = summary_start + summary.size();
  summary.insert(summary.end(), offsets.bytes().begin(), offsets.bytes().end());
  Out footer;
  footer.Put(uint8_t{kFooter}).Put(uint64_t{20}).Put(summary_start).Put(summary_offset_start);
  summary.insert(summary.end(), footer.bytes().begin(), footer.bytes().end());
  Out crc;
  crc.Put(Crc(0, summary));  // from the summary's start through summary_offset_start
  summary.insert(summary.end(), crc.bytes().begin(), crc.bytes().end());
  summary.insert(summary.end(), kMagic, kMagic + 8);
  Write(summary);

  file_.close();
  if (!file_) {
    if (error) *error = tmp_.string() + ": cannot be written";
    return false;
  }
  std::error_code ec;
  fs::rename(tmp_, path_, ec);
  if (ec) {
    if (error) *error = path_.string() + ": " + ec.message();
    return false;
  }
  finished_ = true;
  return true;
}

namespace {

// One pass over an MCAP file's records.
class Scanner {
 public:
  Scanner(const fs::path& path, const McapVisitor* visitor, McapSummary* summary,
          std::string* error)
      : path_(path), visitor_(visitor), summary_(summary), error_(error) {}

  bool Run() {
    file_.open(path_, std::ios::binary);
    if (!file_) return Fail("cannot be opened");
    std::error_code ec;
    size_ = fs::file_size(path_, ec);
    if (ec) return Fail(ec.message());
    std::vector<uint8_t> magic(8);
    if (size_ < 8 || !ReadAt(0, magic) || !std::equal(magic.begin(), magic.end(), kMagic)) {
      return Fail("not an MCAP file (the first 8 bytes are not the magic 0x89 MCAP0 \\r\\n)");
    }
    // The footer, read first, bounds the data section; a file without one
    // is scanned to the end to find the record that was cut.
    uint64_t footer_at = 0, summary_start = 0, summary_offset_start = 0;
    uint32_t summary_crc = 0;
    std::vector<uint8_t> tail(kFooterSize + 8);
    const bool has_footer = size_ >= 16 + kFooterSize && ReadAt(size_ - tail.size(), tail) &&
                            std::equal(tail.end() - 8, tail.end(), kMagic) && tail[0] == kFooter;
    if (has_footer) {
      footer_at = size_ - tail.size();
      In f(std::span<const uint8_t>(tail).subspan(9, 20));
      summary_start = f.Get<uint64_t>("summary_start");
      summary_offset_start = f.Get<uint64_t>("summary_offset_start");
      summary_crc = f.Get<uint32_t>("summary_crc");
      if (summary_start > footer_at || summary_offset_start > footer_at) {
        return Fail("Footer", footer_at, "summary_start or summary_offset_start lies past it");
      }
      if (summary_start != 0 && !ReadSummary(summary_start, footer_at, summary_crc, tail)) {
        return false;
      }
    }
    const uint64_t data_end = !has_footer ? size_ : summary_start ? summary_start : footer_at;
    if (!ScanData(data_end)) return false;
    if (!Consistent()) return false;
    if (!has_footer) {
      return Fail("Footer", size_,
                  "missing: the file ends without a footer and the closing magic (truncated?)");
    }
    return true;
  }

 private:
  bool Fail(const std::string& why) {
    if (error_) *error_ = path_.string() + ": " + why;
    return false;
  }
  bool Fail(const std::string& record, uint64_t at, const std::string& why) {
    return Fail(record + " at byte " + std::to_string(at) + in_chunk_ + ": " + why);
  }
  bool FieldFail(uint8_t op, uint64_t at, const In& in) {
    return Fail(OpName(op), at, "field " + in.failed_field() + " runs past the record's end");
  }
  bool ReadAt(uint64_t at, std::vector<uint8_t>& into) {
    file_.clear();
    file_.seekg(static_cast<std::streamoff>(at));
    file_.read(reinterpret_cast<char*>(into.data()), static_cast<std::streamsize>(into.size()));
    return static_cast<uint64_t>(file_.gcount()) == into.size();
  }

  // The summary agrees with the data section: every chunk index points at
  // a chunk, and the statistics count what is there.
  bool Consistent() {
    for (const auto& [index_at, chunk_at] : indexed_chunks_) {
      if (!chunks_.count(chunk_at)) {
        return Fail("ChunkIndex", index_at,
                    "points at byte " + std::to_string(chunk_at) + ", where no Chunk starts");
      }
    }
    if (const auto& s = summary_->statistics) {
      if (s->message_count != messages_ || s->chunk_count != summary_->chunks) {
        return Fail("Statistics", statistics_at_,
                    "count " + std::to_string(s->message_count) + " messages in " +
                        std::to_string(s->chunk_count) + " chunks, the data section holds " +
                        std::to_string(messages_) + " in " + std::to_string(summary_->chunks));
      }
    }
    return true;
  }

  bool ReadSummary(uint64_t start, uint64_t footer_at, uint32_t crc,
                   const std::vector<uint8_t>& tail) {
    std::vector<uint8_t> s(footer_at - start);
    if (!ReadAt(start, s)) return Fail("summary", start, "cannot be read");
    if (crc != 0) {
      uint32_t computed = Crc(0, s);
      computed = Crc(computed, std::span<const uint8_t>(tail).first(1 + 8 + 16));
      if (computed != crc) {
        return Fail(
            "Footer", footer_at,
            "summary CRC mismatch (stored " + Hex(crc) + ", computed " + Hex(computed) + ")");
      }
      summary_->summary_crc_checked = true;
    }
    for (size_t at = 0; at < s.size();) {
      if (s.size() - at < 9) return Fail("summary", start + at, "a record is cut short");
      const uint8_t op = s[at];
      uint64_t len = 0;
      std::memcpy(&len, &s[at + 1], 8);
      if (len > s.size() - at - 9) {
        return Fail(OpName(op), start + at, "its length runs past the summary's end");
      }
      In in(std::span<const uint8_t>(s).subspan(at + 9, len));
      if (op == kStatistics) {
        McapStatistics st;
        st.message_count = in.Get<uint64_t>("message_count");
        st.schema_count = in.Get<uint16_t>("schema_count");
        st.channel_count = in.Get<uint32_t>("channel_count");
        st.attachment_count = in.Get<uint32_t>("attachment_count");
        st.metadata_count = in.Get<uint32_t>("metadata_count");
        st.chunk_count = in.Get<uint32_t>("chunk_count");
        st.message_start_time = in.Get<uint64_t>("message_start_time");
        st.message_end_time = in.Get<uint64_t>("message_end_time");
        st.channel_message_counts = in.Map<uint16_t, uint64_t>("channel_message_counts");
        if (!in.ok()) return FieldFail(op, start + at, in);
        summary_->statistics = st;
        statistics_at_ = start + at;
      } else if (op == kChunkIndex) {
        in.Get<uint64_t>("message_start_time");
        in.Get<uint64_t>("message_end_time");
        const uint64_t chunk_at = in.Get<uint64_t>("chunk_start_offset");
        if (!in.ok()) return FieldFail(op, start + at, in);
        indexed_chunks_.emplace_back(start + at, chunk_at);
        ++summary_->chunk_indexes;
      } else if (op == kAttachmentIndex) {
        ++summary_->attachment_indexes;
      }
      at += 9 + len;
    }
    return true;
  }

  bool ScanData(uint64_t end) {
    uint32_t crc = Crc(0, std::span<const uint8_t>(kMagic, 8));
    std::vector<uint8_t> content;
    bool first = true;
    for (uint64_t at = 8; at < end;) {
      std::vector<uint8_t> head(9);
      if (end - at < 9 || !ReadAt(at, head)) {
        return Fail("record", at, "cut short: the file ends inside its opcode and length");
      }
      const uint8_t op = head[0];
      uint64_t len = 0;
      std::memcpy(&len, &head[1], 8);
      if (len > end - at - 9) {
        return Fail(OpName(op), at,
                    "its length " + std::to_string(len) + " runs past the end of the " +
                        (end == size_ ? "file (" : "data section (") + std::to_string(end) +
                        " bytes): truncated");
      }
      if (first && op != kHeader) return Fail(OpName(op), at, "the file must begin with a Header");
      first = false;
      content.resize(len);
      if (!ReadAt(at + 9, content)) return Fail(OpName(op), at, "cannot be read");
      if (op == kDataEnd) {
        In in(content);
        const uint32_t stored = in.Get<uint32_t>("data_section_crc");
        if (!in.ok()) return FieldFail(op, at, in);
        if (stored != 0 && stored != crc) {
          return Fail(
              "DataEnd", at,
              "data section CRC mismatch (stored " + Hex(stored) + ", computed " + Hex(crc) + ")");
        }
        summary_->data_crc_checked = stored != 0;
        return true;
      }
      crc = Crc(crc, head);
      crc = Crc(crc, content);
      if (!Handle(op, at, content)) return false;
      at += 9 + len;
    }
    return true;
  }

  bool Handle(uint8_t op, uint64_t at, std::span<const uint8_t> content) {
    In in(content);
    switch (op) {
      case kHeader:
        summary_->profile = in.Str("profile");
        summary_->library = in.Str("library");
        if (!in.ok()) return FieldFail(op, at, in);
        return true;
      case kSchema:
      case kChannel:
      case kMessage:
        return HandleInner(op, at, content);
      case kChunk:
        return HandleChunk(at, content);
      case kMessageIndex:
        ++summary_->message_indexes;
        return true;
      case kAttachment: {
        McapAttachment a;
        a.log_time = in.Get<uint64_t>("log_time");
        a.create_time = in.Get<uint64_t>("create_time");
        a.name = in.Str("name");
        a.media_type = in.Str("media_type");
        const auto data = in.Bytes("data", in.Get<uint64_t>("data"));
        const size_t crc_at = in.offset();
        const uint32_t stored = in.Get<uint32_t>("crc");
        if (!in.ok()) return FieldFail(op, at, in);
        const uint32_t computed = Crc(0, content.first(crc_at));
        if (stored != 0 && stored != computed) {
          return Fail("Attachment '" + a.name + "'", at,
                      "CRC mismatch (stored " + Hex(stored) + ", computed " + Hex(computed) + ")");
        }
        a.data.assign(data.begin(), data.end());
        if (!visitor_ || !visitor_->attachment) return true;
        return Visit(visitor_->attachment(a, &why_), "Attachment '" + a.name + "'", at);
      }
      case kMetadata: {
        const std::string name = in.Str("name");
        const auto m = in.StrMap("metadata");
        if (!in.ok()) return FieldFail(op, at, in);
        if (!visitor_ || !visitor_->metadata) return true;
        return Visit(visitor_->metadata(name, m, &why_), "Metadata '" + name + "'", at);
      }
      default:
        return true;  // other records (and future opcodes) carry nothing a reader needs here
    }
  }

  bool HandleChunk(uint64_t at, std::span<const uint8_t> content) {
    In in(content);
    in.Get<uint64_t>("message_start_time");
    in.Get<uint64_t>("message_end_time");
    const uint64_t uncompressed_size = in.Get<uint64_t>("uncompressed_size");
    const uint32_t stored = in.Get<uint32_t>("uncompressed_crc");
    const std::string compression = in.Str("compression");
    const auto records = in.Bytes("records", in.Get<uint64_t>("records"));
    if (!in.ok()) return FieldFail(kChunk, at, in);
    if (!compression.empty()) {
      return Fail("Chunk", at,
                  "compression '" + compression +
                      "' is not read (only uncompressed chunks; rewrite the file with "
                      "`mcap convert --compression none` or record without compression)");
    }
    if (records.size() != uncompressed_size) {
      return Fail("Chunk", at,
                  "uncompressed_size " + std::to_string(uncompressed_size) + " but " +
                      std::to_string(records.size()) + " bytes of records");
    }
    const uint32_t computed = Crc(0, records);
    if (stored != 0 && stored != computed) {
      return Fail("Chunk", at,
                  "CRC mismatch (stored " + Hex(stored) + ", computed " + Hex(computed) + ")");
    }
    ++summary_->chunks;
    chunks_.insert(at);
    in_chunk_ = " of the Chunk at byte " + std::to_string(at);
    for (size_t r = 0; r < records.size();) {
      if (records.size() - r < 9) return Fail("record", r, "cut short");
      const uint8_t op = records[r];
      uint64_t len = 0;
      std::memcpy(&len, &records[r + 1], 8);
      if (len > records.size() - r - 9) {
        return Fail(OpName(op), r, "its length runs past the chunk's end");
      }
      if (!HandleInner(op, r, records.subspan(r + 9, len))) return false;
      r += 9 + len;
    }
    in_chunk_.clear();
    return true;
  }

  // Schema, Channel and Message records, in a chunk or not.
  bool HandleInner(uint8_t op, uint64_t at, std::span<const uint8_t> content) {
    In in(content);
    auto field_fail = [&] { return FieldFail(op, at, in); };
    if (op == kSchema) {
      McapSchema s;
      s.id = in.Get<uint16_t>("id");
      s.name = in.Str("name");
      s.encoding = in.Str("encoding");
      s.data = in.Str("data");
      if (!in.ok()) return field_fail();
      if (s.id == 0) return Fail("Schema", at, "id 0 is reserved");
      const bool fresh = schemas_.emplace(s.id, s).second;
      if (!fresh || !visitor_ || !visitor_->schema) return true;
      return Visit(visitor_->schema(s, &why_), "Schema '" + s.name + "'", at);
    }
    if (op == kChannel) {
      McapChannel c;
      c.id = in.Get<uint16_t>("id");
      c.schema_id = in.Get<uint16_t>("schema_id");
      c.topic = in.Str("topic");
      c.message_encoding = in.Str("message_encoding");
      c.metadata = in.StrMap("metadata");
      if (!in.ok()) return field_fail();
      if (c.schema_id != 0 && !schemas_.count(c.schema_id)) {
        return Fail("Channel '" + c.topic + "'", at,
                    "schema " + std::to_string(c.schema_id) + " is not defined before it");
      }
      const bool fresh = channels_.emplace(c.id, c).second;
      if (!fresh || !visitor_ || !visitor_->channel) return true;
      return Visit(visitor_->channel(c, &why_), "Channel '" + c.topic + "'", at);
    }
    if (op == kMessage) {
      McapMessage m;
      m.channel_id = in.Get<uint16_t>("channel_id");
      m.sequence = in.Get<uint32_t>("sequence");
      m.log_time = in.Get<uint64_t>("log_time");
      m.publish_time = in.Get<uint64_t>("publish_time");
      if (!in.ok()) return field_fail();
      m.data = in.Rest();
      const auto c = channels_.find(m.channel_id);
      if (c == channels_.end()) {
        return Fail("Message", at,
                    "channel " + std::to_string(m.channel_id) + " is not defined before it");
      }
      ++messages_;
      if (!visitor_ || !visitor_->message) return true;
      return Visit(visitor_->message(m, c->second, &why_),
                   "Message " + std::to_string(m.sequence) + " on " + c->second.topic, at);
    }
    return Fail(OpName(op), at, "is not allowed inside a chunk");
  }

  bool Visit(bool ok, const std::string& record, uint64_t at) {
    if (ok) return true;
    return Fail(record, at, why_);
  }

  fs::path path_;
  const McapVisitor* visitor_;
  McapSummary* summary_;
  std::string* error_;
  std::ifstream file_;
  uint64_t size_ = 0;
  std::map<uint16_t, McapSchema> schemas_;
  std::map<uint16_t, McapChannel> channels_;
  std::string why_;
  std::string in_chunk_;       // where a record inside a chunk lies, for messages
  std::set<uint64_t> chunks_;  // where each chunk starts
  std::vector<std::pair<uint64_t, uint64_t>> indexed_chunks_;  // (index at, chunk at)
  uint64_t messages_ = 0;
  uint64_t statistics_at_ = 0;
};

}  // namespace

bool ReadMcap(const fs::path& path, const McapVisitor& visitor, McapSummary* summary,
              std::string* error) {
  McapSummary local;
  Scanner scanner(path, &visitor, summary ? summary : &local, error);
  return scanner.Run();
}

}  // namespace corral

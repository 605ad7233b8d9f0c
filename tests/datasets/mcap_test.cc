// Tests of the MCAP writer and reader: round trips over random messages and
// chunk sizes, a file laid out by hand from the specification that the
// reader must read, the writer's first bytes, and a failing case for each
// check (truncation, CRCs, compression, unknown channels, not MCAP).
#include "corral/datasets/mcap.h"

#include <zlib.h>

#include <cstring>
#include <fstream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace corral {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class Mcap : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("corral-mcap-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<uint8_t> Load(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  void Save(const fs::path& p, const std::vector<uint8_t>& b) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  }

  struct Read {
    std::vector<McapSchema> schemas;
    std::vector<McapChannel> channels;
    std::vector<McapMessage> messages;
    std::vector<std::vector<uint8_t>> data;
    std::vector<McapAttachment> attachments;
    McapSummary summary;
  };
  // Reads the whole file; nullopt with the error.
  std::optional<Read> ReadAll(const fs::path& p, std::string* error) {
    Read r;
    McapVisitor v;
    v.schema = [&](const McapSchema& s, std::string*) {
      r.schemas.push_back(s);
      return true;
    };
    v.channel = [&](const McapChannel& c, std::string*) {
      r.channels.push_back(c);
      return true;
    };
    v.message = [&](const McapMessage& m, const McapChannel&, std::string*) {
      r.messages.push_back(m);
      r.data.emplace_back(m.data.begin(), m.data.end());
      return true;
    };
    v.attachment = [&](const McapAttachment& a, std::string*) {
      r.attachments.push_back(a);
      return true;
    };
    if (!ReadMcap(p, v, &r.summary, error)) return std::nullopt;
    return r;
  }

  // A file of `messages` messages of 40 to 140 bytes on two channels.
  fs::path WriteSample(uint64_t chunk_size, int messages) {
    const fs::path p = dir_ / "sample.mcap";
    McapWriter::Options o;
    o.chunk_size = chunk_size;
    std::string error;
    auto w = McapWriter::Create(p, o, &error);
    EXPECT_TRUE(w) << error;
    const uint16_t s = w->AddSchema("pkg/msg/A", "ros2msg", "int32 a\n");
    const uint16_t a = w->AddChannel(s, "/a", "cdr", {{"k", "v"}});
    const uint16_t b = w->AddChannel(s, "/b", "cdr");
    w->AddAttachment({5, 6, "notes.txt", "text/plain", {'h', 'i'}});
    for (int k = 0; k < messages; ++k) {
      std::vector<uint8_t> payload(40 + (k * 37) % 100, static_cast<uint8_t>(k));
      w->AddMessage(k % 3 ? a : b, 1000 + 10 * k, 2000 + k, payload);
    }
    EXPECT_TRUE(w->Finish(&error)) << error;
    return p;
  }

  fs::path dir_;
};

// Records laid out by hand from the specification, independent of the
// writer: the oracle for the reader.
class Builder {
 public:
  template <typename T>
  Builder& Put(T v) {
    const size_t at = b_.size();
    b_.resize(at + sizeof(T));
    std::memcpy(b_.data() + at, &v, sizeof(T));
    return *this;
  }
  Builder& Str(const std::string& s) {
    Put(static_cast<uint32_t>(s.size()));
    b_.insert(b_.end(), s.begin(), s.end());
    return *this;
  }
  Builder& Raw(const std::vector<uint8_t>& r) {
    b_.insert(b_.end(), r.begin(), r.end());
    return *this;
  }
  Builder& Record(uint8_t op, const Builder& content) {
    Put(op).Put(static_cast<uint64_t>(content.b_.size()));
    return Raw(content.b_);
  }
  Builder& Magic() { return Raw({0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'}); }
  const std::vector<uint8_t>& bytes() const { return b_; }

 private:
  std::vector<uint8_t> b_;
};

uint32_t Crc(const std::vector<uint8_t>& b) {
  return static_cast<uint32_t>(::crc32(0, b.data(), static_cast<uInt>(b.size())));
}

// magic, header, schema, channel, a chunk of the given compression holding
// two messages, data end, footer without summary, magic.
std::vector<uint8_t> HandMadeFile(const std::string& compression, bool good_crc = true) {
  Builder inner;
  for (uint64_t t : {100u, 200u}) {
    Builder m;
    m.Put(uint16_t{7}).Put(uint32_t{static_cast<uint32_t>(t)}).Put(t).Put(t + 1);
    m.Raw({1, 2, 3, static_cast<uint8_t>(t)});
    inner.Record(0x05, m);
  }
  Builder chunk;
  chunk.Put(uint64_t{100}).Put(uint64_t{200}).Put(static_cast<uint64_t>(inner.bytes().size()));
  chunk.Put(good_crc ? Crc(inner.bytes()) : Crc(inner.bytes()) ^ 1u).Str(compression);
  chunk.Put(static_cast<uint64_t>(inner.bytes().size())).Raw(inner.bytes());
  Builder f;
  f.Magic();
  f.Record(0x01, Builder().Str("ros2").Str("hand"));
  f.Record(0x03, Builder().Put(uint16_t{3}).Str("pkg/msg/A").Str("ros2msg").Str("int32 a\n"));
  Builder ch;
  ch.Put(uint16_t{7}).Put(uint16_t{3}).Str("/a").Str("cdr").Put(uint32_t{0});
  f.Record(0x04, ch);
  f.Record(0x06, chunk);
  f.Record(0x0F, Builder().Put(uint32_t{0}));
  f.Record(0x02, Builder().Put(uint64_t{0}).Put(uint64_t{0}).Put(uint32_t{0}));
  return f.Magic().bytes();
}

TEST_F(Mcap, ReadsAFileLaidOutByHand) {
  Save(dir_ / "hand.mcap", HandMadeFile(""));
  std::string error;
  const auto r = ReadAll(dir_ / "hand.mcap", &error);
  ASSERT_TRUE(r) << error;
  EXPECT_EQ(r->summary.profile, "ros2");
  EXPECT_EQ(r->summary.library, "hand");
  ASSERT_EQ(r->schemas.size(), 1u);
  EXPECT_EQ(r->schemas[0].id, 3);
  EXPECT_EQ(r->schemas[0].data, "int32 a\n");
  ASSERT_EQ(r->channels.size(), 1u);
  EXPECT_EQ(r->channels[0].topic, "/a");
  EXPECT_EQ(r->channels[0].schema_id, 3);
  ASSERT_EQ(r->messages.size(), 2u);
  EXPECT_EQ(r->messages[1].channel_id, 7);
  EXPECT_EQ(r->messages[1].sequence, 200u);
  EXPECT_EQ(r->messages[1].log_time, 200u);
  EXPECT_EQ(r->messages[1].publish_time, 201u);
  EXPECT_EQ(r->data[1], (std::vector<uint8_t>{1, 2, 3, 200}));
  EXPECT_EQ(r->summary.chunks, 1u);
  EXPECT_FALSE(r->summary.statistics);
}

TEST_F(Mcap, WriterBeginsWithMagicAndHeader) {
  const auto bytes = Load(WriteSample(1 << 20, 3));
  Builder expected;
  expected.Magic().Record(0x01, Builder().Str("ros2").Str("corral"));
  ASSERT_GT(bytes.size(), expected.bytes().size());
  EXPECT_TRUE(std::equal(expected.bytes().begin(), expected.bytes().end(), bytes.begin()));
  EXPECT_TRUE(std::equal(bytes.end() - 8, bytes.end(), expected.bytes().begin()));
  // The footer: opcode 0x02, length 20, just before the closing magic.
  EXPECT_EQ(bytes[bytes.size() - 8 - 29], 0x02);
  EXPECT_EQ(bytes[bytes.size() - 8 - 28], 20);
}

TEST_F(Mcap, RoundTripOverRandomMessagesAndChunkSizes) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 12; ++trial) {
    const fs::path p = dir_ / ("t" + std::to_string(trial) + ".mcap");
    McapWriter::Options o;
    o.chunk_size = std::uniform_int_distribution<uint64_t>(1, 4000)(rng);
    std::string error;
    auto w = McapWriter::Create(p, o, &error);
    ASSERT_TRUE(w) << error;
    const int channels = std::uniform_int_distribution<int>(1, 5)(rng);
    for (int c = 0; c < channels; ++c) {
      const uint16_t s = w->AddSchema("pkg/msg/T" + std::to_string(c), "ros2msg", "uint8[] d\n");
      w->AddChannel(s, "/topic" + std::to_string(c), "cdr");
    }
    std::vector<std::tuple<uint16_t, uint64_t, std::vector<uint8_t>>> sent;
    const int n = std::uniform_int_distribution<int>(0, 300)(rng);
    uint64_t t = 0;
    for (int k = 0; k < n; ++k) {
      const auto channel =
          static_cast<uint16_t>(std::uniform_int_distribution<int>(1, channels)(rng));
      t += std::uniform_int_distribution<uint64_t>(0, 1'000'000)(rng);
      std::vector<uint8_t> d(std::uniform_int_distribution<size_t>(0, 500)(rng));
      for (uint8_t& b : d) b = static_cast<uint8_t>(rng());
      w->AddMessage(channel, t, t + 3, d);
      sent.emplace_back(channel, t, d);
    }
    ASSERT_TRUE(w->Finish(&error)) << error;
    const auto r = ReadAll(p, &error);
    ASSERT_TRUE(r) << error;
    ASSERT_EQ(r->messages.size(), sent.size());
    std::map<uint16_t, uint32_t> sequence;
    for (size_t k = 0; k < sent.size(); ++k) {
      const auto& [channel, time, data] = sent[k];
      EXPECT_EQ(r->messages[k].channel_id, channel);
      EXPECT_EQ(r->messages[k].log_time, time);
      EXPECT_EQ(r->messages[k].publish_time, time + 3);
      EXPECT_EQ(r->messages[k].sequence, sequence[channel]++);
      EXPECT_EQ(r->data[k], data) << "message " << k;
    }
    ASSERT_TRUE(r->summary.statistics);
    const McapStatistics& s = *r->summary.statistics;
    EXPECT_EQ(s.message_count, sent.size());
    EXPECT_EQ(s.channel_count, static_cast<uint32_t>(channels));
    EXPECT_EQ(s.chunk_count, r->summary.chunks);
    EXPECT_EQ(r->summary.chunk_indexes, r->summary.chunks);
    EXPECT_GE(r->summary.message_indexes, r->summary.chunks);
    uint64_t counted = 0;
    for (const auto& [channel, count] : s.channel_message_counts) {
      EXPECT_EQ(count, sequence[channel]);
      counted += count;
    }
    EXPECT_EQ(counted, sent.size());
    if (!sent.empty()) {
      EXPECT_EQ(s.message_start_time, std::get<1>(sent.front()));
      EXPECT_EQ(s.message_end_time, std::get<1>(sent.back()));
      EXPECT_GE(r->summary.chunks, 1u);
    }
    EXPECT_TRUE(r->summary.data_crc_checked);
    EXPECT_TRUE(r->summary.summary_crc_checked);
  }
}

TEST_F(Mcap, AttachmentsAndChannelMetadataSurvive) {
  std::string error;
  const auto r = ReadAll(WriteSample(300, 20), &error);
  ASSERT_TRUE(r) << error;
  ASSERT_EQ(r->attachments.size(), 1u);
  EXPECT_EQ(r->attachments[0].name, "notes.txt");
  EXPECT_EQ(r->attachments[0].media_type, "text/plain");
  EXPECT_EQ(r->attachments[0].log_time, 5u);
  EXPECT_EQ(r->attachments[0].create_time, 6u);
  EXPECT_EQ(r->attachments[0].data, (std::vector<uint8_t>{'h', 'i'}));
  EXPECT_EQ(r->summary.attachment_indexes, 1u);
  ASSERT_EQ(r->channels.size(), 2u);
  EXPECT_EQ(r->channels[0].metadata.at("k"), "v");
  EXPECT_GT(r->summary.chunks, 3u);
}

TEST_F(Mcap, RefusesATruncatedFileNamingTheRecord) {
  const fs::path p = WriteSample(1000, 100);
  auto bytes = Load(p);
  bytes.resize(bytes.size() / 2);
  Save(p, bytes);
  std::string error;
  EXPECT_FALSE(ReadAll(p, &error));
  EXPECT_THAT(error, HasSubstr(p.string() + ": "));
  EXPECT_THAT(error, HasSubstr(" at byte "));
  EXPECT_THAT(error, HasSubstr("runs past the end of the file"));
  EXPECT_THAT(error, HasSubstr("truncated"));
}

TEST_F(Mcap, RefusesABadChunkCrc) {
  Save(dir_ / "bad.mcap", HandMadeFile("", false));
  std::string error;
  EXPECT_FALSE(ReadAll(dir_ / "bad.mcap", &error));
  EXPECT_THAT(error, HasSubstr("bad.mcap: Chunk at byte "));
  EXPECT_THAT(error, HasSubstr("CRC mismatch"));
}

TEST_F(Mcap, RefusesAFlippedByteInAWrittenChunk) {
  const fs::path p = WriteSample(1 << 20, 10);
  auto bytes = Load(p);
  // Message 4's payload: 40 + (4 * 37) % 100 = 88 bytes of value 4, the only such run.
  const std::vector<uint8_t> run(88, 4);
  const auto at = std::search(bytes.begin(), bytes.end(), run.begin(), run.end());
  ASSERT_NE(at, bytes.end());
  at[10] ^= 0xFF;
  Save(p, bytes);
  std::string error;
  EXPECT_FALSE(ReadAll(p, &error));
  EXPECT_THAT(error, HasSubstr("Chunk at byte"));
  EXPECT_THAT(error, HasSubstr("CRC mismatch"));
}

TEST_F(Mcap, RefusesABadSummaryCrc) {
  const fs::path p = WriteSample(1 << 20, 10);
  auto bytes = Load(p);
  bytes[bytes.size() - 8 - 4] ^= 0x01;  // the footer's summary_crc
  Save(p, bytes);
  std::string error;
  EXPECT_FALSE(ReadAll(p, &error));
  EXPECT_THAT(error, HasSubstr("Footer at byte"));
  EXPECT_THAT(error, HasSubstr("summary CRC mismatch"));
}

// The summary's records: (opcode, offset of the record) from the footer.
std::vector<std::pair<uint8_t, size_t>> SummaryRecords(const std::vector<uint8_t>& f) {
  uint64_t start = 0;
  std::memcpy(&start, &f[f.size() - 8 - 20], 8);
  std::vector<std::pair<uint8_t, size_t>> records;
  for (size_t at = start; at < f.size() - 8 - 29;) {
    uint64_t len = 0;
    std::memcpy(&len, &f[at + 1], 8);
    records.emplace_back(f[at], at);
    at += 9 + len;
  }
  return records;
}

TEST_F(Mcap, RefusesASummaryThatDisagreesWithTheData) {
  const fs::path p = WriteSample(300, 20);
  const auto good = Load(p);
  std::string error;
  int altered = 0;
  for (const auto& [op, at] : SummaryRecords(good)) {
    if (op != 0x0B && op != 0x08) continue;
    ++altered;
    auto bytes = good;
    // Statistics: message_count + 1; ChunkIndex: chunk_start_offset + 1.
    ++bytes[at + 9 + (op == 0x0B ? 0 : 16)];
    std::memset(&bytes[bytes.size() - 8 - 4], 0, 4);  // summary_crc 0: not checked
    Save(p, bytes);
    EXPECT_FALSE(ReadAll(p, &error)) << int{op};
    EXPECT_THAT(
        error,
        HasSubstr(op == 0x0B ? "Statistics at byte " + std::to_string(at) + ": count 21 messages"
                             : "ChunkIndex at byte " + std::to_string(at) + ": points at byte"));
  }
  EXPECT_GT(altered, 3);  // the statistics and several chunk indexes
  Save(p, good);
  EXPECT_TRUE(ReadAll(p, &error)) << error;
}

TEST_F(Mcap, RefusesACompressedChunk) {
  Save(dir_ / "zstd.mcap", HandMadeFile("zstd"));
  std::string error;
  EXPECT_FALSE(ReadAll(dir_ / "zstd.mcap", &error));
  EXPECT_THAT(error, HasSubstr("zstd.mcap: Chunk at byte "));
  EXPECT_THAT(error, HasSubstr("compression 'zstd' is not read"));
}

TEST_F(Mcap, RefusesAMessageOnAnUnknownChannel) {
  Builder f;
  f.Magic().Record(0x01, Builder().Str("").Str(""));
  Builder m;
  m.Put(uint16_t{9}).Put(uint32_t{0}).Put(uint64_t{1}).Put(uint64_t{1});
  f.Record(0x05, m).Record(0x0F, Builder().Put(uint32_t{0}));
  f.Record(0x02, Builder().Put(uint64_t{0}).Put(uint64_t{0}).Put(uint32_t{0})).Magic();
  Save(dir_ / "orphan.mcap", f.bytes());
  std::string error;
  EXPECT_FALSE(ReadAll(dir_ / "orphan.mcap", &error));
  EXPECT_THAT(error, HasSubstr("Message at byte"));
  EXPECT_THAT(error, HasSubstr("channel 9 is not defined before it"));
}

TEST_F(Mcap, RefusesWhatIsNotMcap) {
  Save(dir_ / "x.mcap", {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'});
  std::string error;
  EXPECT_FALSE(ReadAll(dir_ / "x.mcap", &error));
  EXPECT_THAT(error, HasSubstr("x.mcap: not an MCAP file"));
  EXPECT_FALSE(ReadAll(dir_ / "missing.mcap", &error));
  EXPECT_THAT(error, HasSubstr("missing.mcap: cannot be opened"));
}

TEST_F(Mcap, VisitorRefusalCarriesTheRecord) {
  const fs::path p = WriteSample(1 << 20, 5);
  McapVisitor v;
  v.message = [](const McapMessage& m, const McapChannel&, std::string* why) {
    if (m.sequence < 1) return true;
    *why = "no thanks";
    return false;
  };
  std::string error;
  EXPECT_FALSE(ReadMcap(p, v, nullptr, &error));
  EXPECT_THAT(error, HasSubstr("Message 1 on /a at byte"));
  EXPECT_THAT(error, HasSubstr("of the Chunk at byte"));
  EXPECT_THAT(error, HasSubstr(": no thanks"));
}

TEST_F(Mcap, WriterChecksItsIds) {
  std::string error;
  auto w = McapWriter::Create(dir_ / "ids.mcap", {}, &error);
  ASSERT_TRUE(w) << error;
  EXPECT_DEATH(w->AddMessage(1, 0, 0, std::vector<uint8_t>{}), "unknown channel id");
  EXPECT_DEATH(w->AddChannel(1, "/x", "cdr"), "unknown schema id");
}

TEST_F(Mcap, WriterIsAtomicAndNeverOverwrites) {
  const fs::path p = dir_ / "out.mcap";
  std::string error;
  {
    auto w = McapWriter::Create(p, {}, &error);
    ASSERT_TRUE(w) << error;
    w->AddMessage(w->AddChannel(0, "/x", "cdr"), 1, 1, std::vector<uint8_t>{1});
    EXPECT_TRUE(fs::exists(w->temporary_path()));
    EXPECT_FALSE(fs::exists(p));
  }
  EXPECT_TRUE(fs::is_empty(dir_));  // no file, no temporary left behind
  Save(p, {1});
  EXPECT_FALSE(McapWriter::Create(p, {}, &error));
  EXPECT_THAT(error, HasSubstr("exists"));
  McapWriter::Options bad;
  bad.chunk_size = 0;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("chunk_size"));
}

}  // namespace
}  // namespace corral

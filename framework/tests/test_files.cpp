// The result-file writers (engine/files) on a disk that fills up (issue 14, item 4): every
// failed write is an Error naming the file and the system's reason, no temporary file stays
// behind, and a file that was complete before stays complete.
#include "engine/files.hpp"

#include "flexloc/errors.hpp"
#include "small_filesystem.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <filesystem>
#include <functional>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>

using flexloc::engine::LineWriter;
using flexloc::engine::write_all;
using flexloc::engine::write_text_atomic;

namespace {

namespace fs = std::filesystem;

std::string read_file(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class Files : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("flexloc_files_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
    }
    void TearDown() override {
        ::umount2(dir_.c_str(), MNT_DETACH);  // the mount lives in this process' namespace only
        fs::remove_all(dir_);
    }
    // A tmpfs at dir_ with `free_pages` pages left.
    void mount_full(std::size_t free_pages) {
        const std::string why = flexloc::testing::mount_tmpfs_with_free_pages(dir_, free_pages);
        ASSERT_EQ(why, "") << "this test needs a small tmpfs (root, or unprivileged user namespaces)";
    }
    std::string expect_write_error(const std::function<void()>& write, const fs::path& file) {
        try {
            write();
        } catch (const flexloc::Error& e) {
            const std::string message = e.what();
            EXPECT_NE(message.find("No space left on device"), std::string::npos) << message;
            EXPECT_NE(message.find(file.string()), std::string::npos) << message;
            return message;
        }
        ADD_FAILURE() << "writing " << file << " on a full disk did not fail";
        return "";
    }
    fs::path dir_;
};

const std::size_t kPage = static_cast<std::size_t>(::getpagesize());

TEST_F(Files, AtomicWriteOnAFullDiskNamesTheReasonAndLeavesNoTemporaryFile) {
    mount_full(1);
    const fs::path result = dir_ / "result.json";
    const std::string first = std::string(kPage / 2, 'a') + "\n";
    write_text_atomic(result, first);  // fits in the free page
    ASSERT_EQ(read_file(result), first);
    // The rewrite needs a second page for its temporary file while the first one still holds the
    // old text: it fails, and the old file stays as it was.
    const std::string message =
        expect_write_error([&] { write_text_atomic(result, std::string(kPage / 2, 'b') + "\n"); }, result);
    EXPECT_NE(message.find("result.json.tmp was removed"), std::string::npos) << message;
    EXPECT_FALSE(fs::exists(dir_ / "result.json.tmp"));
    EXPECT_EQ(read_file(result), first);
    // Larger than the free space on an empty name: nothing of it stays.
    const fs::path big = dir_ / "history.csv";
    expect_write_error([&] { write_text_atomic(big, std::string(3 * kPage, 'c')); }, big);
    EXPECT_FALSE(fs::exists(big));
    EXPECT_FALSE(fs::exists(dir_ / "history.csv.tmp"));
}

TEST_F(Files, LineWriterStopsAtTheFirstLineThatDoesNotFit) {
    mount_full(1);
    const fs::path history = dir_ / "history.csv";
    LineWriter writer(history);
    const std::string line(99, 'x');  // 100 bytes with the newline
    std::size_t written = 0;
    try {
        for (; written < 1000; ++written) writer.write_line(line);
    } catch (const flexloc::Error& e) {
        EXPECT_NE(std::string(e.what()).find("No space left on device"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(history.string()), std::string::npos) << e.what();
    }
    // One page holds 40 whole lines; the 41st is cut at the page end and reported.
    EXPECT_EQ(written, kPage / 100);
    EXPECT_EQ(fs::file_size(history), kPage);
    EXPECT_EQ(read_file(history).substr(0, written * 100).find_first_not_of(line + "\n"), std::string::npos);
    EXPECT_NO_THROW(writer.close());
}

TEST_F(Files, WriteAllNamesTheReason) {
    const int fd = ::open("/dev/full", O_WRONLY | O_CLOEXEC);
    ASSERT_GE(fd, 0);
    try {
        write_all(fd, "one row\n", "/dev/full");
        ADD_FAILURE() << "a write to /dev/full succeeded";
    } catch (const flexloc::Error& e) {
        EXPECT_STREQ(e.what(), "cannot write /dev/full: No space left on device");
    }
    ::close(fd);
}

TEST_F(Files, OpeningInAMissingDirectoryNamesTheReason) {
    const fs::path path = dir_ / "no" / "such" / "dir" / "result.json";
    try {
        write_text_atomic(path, "{}\n");
        ADD_FAILURE() << "writing into a missing directory succeeded";
    } catch (const flexloc::Error& e) {
        EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos) << e.what();
    }
    EXPECT_THROW(LineWriter{path}, flexloc::Error);
}

}  // namespace

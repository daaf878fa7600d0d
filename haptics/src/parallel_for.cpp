#include "pliant/haptics/parallel_for.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace pliant::haptics {

core::ParallelFor MachineThreads() {
  return [](int count, const std::function<void(int)>& item) {
    const unsigned hardware = std::max(1u, std::thread::hardware_concurrency());
    const int threads = std::min({static_cast<int>(std::min(hardware, 8u)), count});
    std::atomic<int> next{0};
    std::atomic<bool> failed{false};
    std::exception_ptr error;
    std::mutex error_mutex;
    const auto work = [&]() {
      for (int i = next++; i < count && !failed; i = next++) {
        try {
          item(i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (!error) error = std::current_exception();
          failed = true;
        }
      }
    };
    std::vector<std::thread> helpers;
    helpers.reserve(threads > 1 ? threads - 1 : 0);
    for (int t = 1; t < threads; ++t) {
      try {
        helpers.emplace_back(work);
      } catch (const std::system_error&) {
        break;  // no more threads: the ones started (and this one) take every item
      }
    }
    work();
    for (std::thread& t : helpers) t.join();
    if (error) std::rethrow_exception(error);
  };
}

}  // namespace pliant::haptics

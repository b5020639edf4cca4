#pragma once
//! One worker thread that runs one job at a time beside its owner's thread (the pipeline's next
//! sweep of C(t), SPEC §1.9: no frame waits for a sweep that could run between frames).
#include <condition_variable>
#include <functional>
#include <future>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

namespace closerange {

//! Runs the jobs handed to `submit` on a thread of its own, one at a time, in the order given;
//! each job's result or exception reaches the caller through the future `submit` returns (an
//! exception thrown by a job is rethrown by that future's get(); a future dropped unread drops it).
//! The thread starts at the first submit and ends with the worker: the destructor waits for the
//! job in flight (a job is not interrupted; its owner bounds how long one takes) and drops a job
//! not yet started (its future reports std::future_errc::broken_promise).
//! Thread safety: submit and the destructor are called by one owning thread; the jobs run on the
//! worker thread and must only read what the owner does not write while they run.
template <class T>
class BackgroundWorker {
 public:
  BackgroundWorker() = default;
  BackgroundWorker(const BackgroundWorker&) = delete;
  BackgroundWorker& operator=(const BackgroundWorker&) = delete;
  ~BackgroundWorker() {
    {
      const std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  //! Runs `job` on the worker thread, after the job in flight, if any, has finished (this call
  //! waits for it). The returned future holds the job's result or its exception.
  std::future<T> submit(std::function<T()> job) {
    std::packaged_task<T()> task(std::move(job));
    std::future<T> result = task.get_future();
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return !job_ && !running_; });
    job_.emplace(std::move(task));
    if (!thread_.joinable()) thread_ = std::thread([this] { run(); });
    lock.unlock();
    wake_.notify_one();
    return result;
  }

  //! Whether a job is queued or running.
  bool busy() const {
    const std::lock_guard lock(mutex_);
    return job_.has_value() || running_;
  }

 private:
  void run() {
    std::unique_lock lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return stop_ || job_.has_value(); });
      if (stop_) return;  // a job queued behind is dropped: its future reports a broken promise
      std::packaged_task<T()> task = std::move(*job_);
      job_.reset();
      running_ = true;
      lock.unlock();
      task();  // an exception is stored in the task's future
      lock.lock();
      running_ = false;
      done_.notify_all();
    }
  }

  mutable std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::optional<std::packaged_task<T()>> job_;
  bool running_ = false, stop_ = false;
  std::thread thread_;  //!< joined by the destructor before the members it reads go
};

}  // namespace closerange

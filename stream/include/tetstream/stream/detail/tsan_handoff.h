// tetstream — telling ThreadSanitizer about TBB's hand-offs.
//
// Debian's libtbb is not built with ThreadSanitizer, so the synchronisation
// inside it (a pipeline passing an item from one stage to the next, a task
// arena finishing) is invisible to TSan, which then reports the plain
// hand-over of data as a race. Each hand-off point releases the object
// handed over and the receiver acquires it; outside a TSan build these are
// no-ops.
#pragma once

#if defined(__SANITIZE_THREAD__)
#include <sanitizer/tsan_interface.h>
#define TETSTREAM_HANDOFF_RELEASE(p) __tsan_release(const_cast<void*>(static_cast<const volatile void*>(p)))
#define TETSTREAM_HANDOFF_ACQUIRE(p) __tsan_acquire(const_cast<void*>(static_cast<const volatile void*>(p)))
#else
#define TETSTREAM_HANDOFF_RELEASE(p) ((void)(p))
#define TETSTREAM_HANDOFF_ACQUIRE(p) ((void)(p))
#endif

//! HostSupport host (filled in next).

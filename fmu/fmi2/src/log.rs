//! Logging through the importer's `fmi2CallbackLogger`, with the categories declared in
//! modelDescription.xml. Messages are formatted into a fixed stack buffer: logging never
//! allocates (so a logged `fmi2DoStep` stays allocation-free too).

use std::ffi::{c_char, CString};
use std::fmt::{self, Write};

use super::types::{CallbackLogger, ComponentEnvironment, Status};

/// A log category of the FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    /// Messages returned with fmi2Warning.
    StatusWarning,
    /// Messages returned with fmi2Discard.
    StatusDiscard,
    /// Messages returned with fmi2Error.
    StatusError,
    /// Messages returned with fmi2Fatal.
    StatusFatal,
    /// Every fmi2 call with its arguments, and informational messages.
    Calls,
}

/// Name, bit and description of each category; `logAll` selects every category.
pub const CATEGORIES: &[(&str, u32, &str)] = &[
    ("logStatusWarning", 1 << 0, "Messages returned with fmi2Warning"),
    ("logStatusDiscard", 1 << 1, "Messages returned with fmi2Discard"),
    ("logStatusError", 1 << 2, "Messages returned with fmi2Error"),
    ("logStatusFatal", 1 << 3, "Messages returned with fmi2Fatal"),
    ("logCalls", 1 << 4, "Every fmi2 function call with its arguments, and informational messages"),
    ("logAll", ALL, "All of the categories above"),
];

/// Every category.
pub const ALL: u32 = 0b1_1111;
/// The status categories (enabled even when loggingOn = fmi2False at instantiation).
pub const STATUS: u32 = 0b0_1111;

impl Category {
    /// Bit in the enabled mask.
    pub fn bit(self) -> u32 {
        match self {
            Category::StatusWarning => 1 << 0,
            Category::StatusDiscard => 1 << 1,
            Category::StatusError => 1 << 2,
            Category::StatusFatal => 1 << 3,
            Category::Calls => 1 << 4,
        }
    }

    /// NUL-terminated name passed to the logger.
    pub fn c_name(self) -> &'static [u8] {
        match self {
            Category::StatusWarning => b"logStatusWarning\0",
            Category::StatusDiscard => b"logStatusDiscard\0",
            Category::StatusError => b"logStatusError\0",
            Category::StatusFatal => b"logStatusFatal\0",
            Category::Calls => b"logCalls\0",
        }
    }

    /// The category of a message returned with `status`.
    pub fn of_status(status: Status) -> Category {
        match status {
            Status::Ok | Status::Pending => Category::Calls,
            Status::Warning => Category::StatusWarning,
            Status::Discard => Category::StatusDiscard,
            Status::Error => Category::StatusError,
            Status::Fatal => Category::StatusFatal,
        }
    }
}

/// Mask of a category name (`logAll` = all), or None.
pub fn category_mask(name: &str) -> Option<u32> {
    CATEGORIES.iter().find(|(n, _, _)| *n == name).map(|(_, b, _)| *b)
}

/// The logger of one instance.
pub struct Logger {
    callback: CallbackLogger,
    env: ComponentEnvironment,
    instance_name: CString,
    /// Enabled categories (bits of [`CATEGORIES`]).
    pub enabled: u32,
}

const BUF: usize = 4096;

/// A fixed buffer that escapes `%` as `%%` (the message is a printf format), drops NUL
/// bytes and truncates on a character boundary.
struct MsgBuf {
    buf: [u8; BUF],
    len: usize,
    truncated: bool,
}

impl Write for MsgBuf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for ch in s.chars() {
            if self.truncated {
                break;
            }
            let mut tmp = [0u8; 4];
            let enc: &[u8] = match ch {
                '\0' => continue,
                '%' => b"%%",
                c => c.encode_utf8(&mut tmp).as_bytes(),
            };
            // keep room for "..." and the NUL
            if self.len + enc.len() + 4 > BUF {
                self.truncated = true;
                break;
            }
            self.buf[self.len..self.len + enc.len()].copy_from_slice(enc);
            self.len += enc.len();
        }
        Ok(())
    }
}

impl Logger {
    /// A logger on the importer's callback.
    pub fn new(callback: CallbackLogger, env: ComponentEnvironment, instance_name: CString, enabled: u32) -> Logger {
        Logger { callback, env, instance_name, enabled }
    }

    /// The instance name.
    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("?")
    }

    /// Whether a category is enabled (and a callback is present).
    pub fn enabled(&self, c: Category) -> bool {
        self.callback.is_some() && self.enabled & c.bit() != 0
    }

    /// Log a message with `status` in `category` if it is enabled. Never allocates.
    pub fn log(&self, status: Status, category: Category, args: fmt::Arguments<'_>) {
        if !self.enabled(category) {
            return;
        }
        let Some(cb) = self.callback else { return };
        let mut m = MsgBuf { buf: [0; BUF], len: 0, truncated: false };
        let _ = m.write_fmt(args);
        if m.truncated {
            let l = m.len;
            m.buf[l..l + 3].copy_from_slice(b"...");
            m.len += 3;
        }
        m.buf[m.len] = 0;
        // SAFETY: every pointer is NUL-terminated and outlives the call; no varargs are passed
        // and the message has no unescaped `%`.
        unsafe {
            cb(
                self.env,
                self.instance_name.as_ptr(),
                status,
                category.c_name().as_ptr() as *const c_char,
                m.buf.as_ptr() as *const c_char,
            )
        }
    }

    /// Log a message in the category of its status.
    pub fn status(&self, status: Status, args: fmt::Arguments<'_>) {
        self.log(status, Category::of_status(status), args)
    }

    /// Log an error message.
    pub fn error(&self, args: fmt::Arguments<'_>) {
        self.status(Status::Error, args)
    }

    /// Log a warning.
    pub fn warning(&self, args: fmt::Arguments<'_>) {
        self.status(Status::Warning, args)
    }

    /// Log an informational message (logCalls).
    pub fn info(&self, args: fmt::Arguments<'_>) {
        self.log(Status::Ok, Category::Calls, args)
    }
}

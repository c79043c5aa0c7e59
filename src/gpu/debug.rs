//! Validation-layer messages, collected rather than only logged, so tests can fail on them
//! (the canary).

use std::ffi::{c_void, CStr};
use std::sync::Mutex;

use ash::vk;

/// Where the debug messenger puts what the layers say ([`Gpu::validation_sink`](super::Gpu::validation_sink)
/// hands out a handle that outlives the `Gpu`).
#[derive(Debug, Default)]
pub struct DebugSink {
    errors: Mutex<Vec<String>>,
    warnings: Mutex<Vec<String>>,
}

impl DebugSink {
    /// Takes (and clears) the validation errors seen so far.
    pub fn take_errors(&self) -> Vec<String> {
        std::mem::take(&mut *self.errors.lock().unwrap())
    }

    /// Takes (and clears) the validation warnings seen so far.
    pub fn take_warnings(&self) -> Vec<String> {
        std::mem::take(&mut *self.warnings.lock().unwrap())
    }
}

/// The messenger callback. `user_data` is the `DebugSink` the instance owns.
///
/// # Safety
/// Called by the loader with a valid callback-data pointer; `user_data` points to a `DebugSink`
/// that outlives the messenger (the instance destroys the messenger before dropping its `Arc`
/// of the sink, or leaks both when the device is lost).
pub(super) unsafe extern "system" fn callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: per the Vulkan spec `data` is valid for the duration of the call; its strings are
    // NUL-terminated or null.
    let message = unsafe {
        let data = &*data;
        let id = if data.p_message_id_name.is_null() {
            String::new()
        } else {
            CStr::from_ptr(data.p_message_id_name)
                .to_string_lossy()
                .into_owned()
        };
        let text = if data.p_message.is_null() {
            String::new()
        } else {
            CStr::from_ptr(data.p_message)
                .to_string_lossy()
                .into_owned()
        };
        format!("[{id}] {text}")
    };
    // SAFETY: see the function's contract.
    let sink = unsafe { &*(user_data as *const DebugSink) };
    let is_validation = types.contains(vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION);
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log::error!("vulkan: {message}");
        sink.errors.lock().unwrap().push(message);
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        log::warn!("vulkan: {message}");
        if is_validation {
            sink.warnings.lock().unwrap().push(message);
        }
    } else {
        log::debug!("vulkan: {message}");
    }
    vk::FALSE
}

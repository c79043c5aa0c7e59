//! The Vulkan loader (opened at run time), the instance, and the validation layer with its
//! debug messenger.

use std::ffi::{c_char, CStr};
use std::sync::Arc;

use ash::{ext::debug_utils, vk};

use super::debug::{self, DebugSink};
use super::{GpuError, VkResultExt};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Instance-level state; destroyed last (see `DeviceShared::drop`).
pub(super) struct InstanceShared {
    /// Keeps the loader library loaded for the instance's life.
    #[allow(dead_code)]
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub debug_utils: Option<debug_utils::Instance>,
    messenger: vk::DebugUtilsMessengerEXT,
    /// Shared so its address stays fixed for the messenger's `user_data`, and so a caller can
    /// keep it past the instance to read what the layer said while objects were destroyed.
    pub sink: Arc<DebugSink>,
    /// Whether the Khronos validation layer is active.
    pub validation: bool,
}

impl InstanceShared {
    pub fn new(want_validation: bool) -> Result<Self, GpuError> {
        // SAFETY: loading the system's Vulkan loader runs its initialisers; it is the library
        // the Vulkan spec asks applications to load, and nothing else is loaded.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| GpuError::NoLoader(e.to_string()))?;

        // SAFETY: plain enumeration queries on a loaded entry.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }
            .vk("vkEnumerateInstanceLayerProperties")?;
        let exts = unsafe { entry.enumerate_instance_extension_properties(None) }
            .vk("vkEnumerateInstanceExtensionProperties")?;
        let has_layer = layers
            .iter()
            .any(|l| l.layer_name_as_c_str().ok() == Some(VALIDATION_LAYER));
        let has_debug_utils = exts
            .iter()
            .any(|e| e.extension_name_as_c_str().ok() == Some(debug_utils::NAME));
        let validation = want_validation && has_layer && has_debug_utils;
        if want_validation && !validation {
            log::warn!(
                "validation requested but VK_LAYER_KHRONOS_validation is not installed \
                 (Debian: vulkan-validationlayers; tools/setup.sh installs it)"
            );
        }

        let app = vk::ApplicationInfo::default()
            .application_name(c"texmap")
            .engine_name(c"texmap")
            .api_version(vk::API_VERSION_1_2);
        let mut layer_names: Vec<*const c_char> = Vec::new();
        let mut ext_names: Vec<*const c_char> = Vec::new();
        if validation {
            layer_names.push(VALIDATION_LAYER.as_ptr());
        }
        if has_debug_utils {
            ext_names.push(debug_utils::NAME.as_ptr());
        }
        let sink = Arc::new(DebugSink::default());
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                    | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(debug::callback))
            .user_data(Arc::as_ptr(&sink) as *mut _);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        if validation {
            // Also catches messages from vkCreateInstance / vkDestroyInstance themselves.
            info = info.push_next(&mut messenger_info);
        }
        // SAFETY: every pointer in `info` refers to locals that outlive the call.
        let instance = unsafe { entry.create_instance(&info, None) }.map_err(|e| match e {
            vk::Result::ERROR_INCOMPATIBLE_DRIVER => {
                GpuError::NoDevice("the Vulkan loader found no driver".into())
            }
            result => GpuError::Vk {
                call: "vkCreateInstance",
                result,
            },
        })?;

        let (debug_utils, messenger) = if has_debug_utils {
            let du = debug_utils::Instance::new(&entry, &instance);
            let messenger = if validation {
                // SAFETY: `sink` is owned by the returned struct, which destroys the messenger
                // before its `Arc` is dropped (or, on device loss, leaks both).
                unsafe { du.create_debug_utils_messenger(&messenger_info, None) }
                    .vk("vkCreateDebugUtilsMessengerEXT")?
            } else {
                vk::DebugUtilsMessengerEXT::null()
            };
            (Some(du), messenger)
        } else {
            (None, vk::DebugUtilsMessengerEXT::null())
        };
        Ok(Self {
            entry,
            instance,
            debug_utils,
            messenger,
            sink,
            validation,
        })
    }
}

impl Drop for InstanceShared {
    fn drop(&mut self) {
        // SAFETY: all device-level objects are gone (DeviceShared drops first, by construction);
        // the messenger was created from this instance.
        unsafe {
            if let Some(du) = &self.debug_utils {
                if self.messenger != vk::DebugUtilsMessengerEXT::null() {
                    du.destroy_debug_utils_messenger(self.messenger, None);
                }
            }
            self.instance.destroy_instance(None);
        }
    }
}

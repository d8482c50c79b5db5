//! The `extern "C"` surface of `loader.cpp` and the one module of this crate with `unsafe`
//! code (the workspace denies it; this module allows it): raw declarations, the trampolines the
//! C++ nodes call back into, and a [`Handle`] that owns one loaded tree.
//!
//! The rules that keep it sound:
//! - C++ exceptions never reach Rust: every `policyc_btcpp_*` function catches them all and
//!   returns an error string (malloc'd by the loader, freed here with
//!   `policyc_btcpp_string_free`).
//! - Rust panics never reach C++: each trampoline runs the world under `catch_unwind`, keeps
//!   the payload in the [`Context`] and returns [`CALLBACK_FAILED`]; the loader then abandons
//!   the tick with an exception, and the caller re-raises the panic once back in Rust.
//! - The context outlives the tree: [`Handle`] frees the tree (which halts it and may call back)
//!   before it frees the context, and the context's address never changes (it is boxed).

#![allow(unsafe_code)]

use std::any::Any;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::{self, NonNull};

use crate::{Event, EventKind, ScriptedWorld, Status};

/// Callback codes, shared with `PolicycBtcppCode` in `loader.cpp`.
const FALSE_OR_RUNNING: c_int = 0;
const TRUE_OR_SUCCESS: c_int = 1;
const FAILURE: c_int = 2;
const CALLBACK_FAILED: c_int = -1;

type Callback = unsafe extern "C" fn(*mut c_void, *const c_char, *const *const c_char, usize) -> c_int;

/// `PolicycBtcppCallbacks` of `loader.cpp`.
#[repr(C)]
struct Callbacks {
    context: *mut c_void,
    condition: Callback,
    action_start: Callback,
    action_running: Callback,
    action_halted: Callback,
}

/// `PolicycBtcppTree` of `loader.cpp`, only ever behind a pointer.
#[repr(C)]
struct RawTree {
    _private: [u8; 0],
}

unsafe extern "C" {
    fn policyc_btcpp_load(
        xml: *const c_char,
        length: usize,
        callbacks: *const Callbacks,
        error: *mut *mut c_char,
    ) -> *mut RawTree;
    fn policyc_btcpp_tick(tree: *mut RawTree, error: *mut *mut c_char) -> c_int;
    fn policyc_btcpp_halt(tree: *mut RawTree, error: *mut *mut c_char) -> c_int;
    fn policyc_btcpp_outline(tree: *const RawTree, error: *mut *mut c_char) -> *mut c_char;
    fn policyc_btcpp_node_count(tree: *const RawTree) -> usize;
    fn policyc_btcpp_free(tree: *mut RawTree);
    fn policyc_btcpp_builtin_ids(error: *mut *mut c_char) -> *mut c_char;
    fn policyc_btcpp_set_reactive_exceptions(enable: c_int);
    fn policyc_btcpp_string_free(text: *mut c_char);
}

/// The IDs a fresh `BT::BehaviorTreeFactory` registers itself, sorted.
pub(crate) fn builtin_ids() -> Result<Vec<String>, String> {
    let mut error = ptr::null_mut();
    // SAFETY: no arguments but the error slot; the loader returns a string it allocated.
    let text = unsafe { policyc_btcpp_builtin_ids(&mut error) };
    let text = take_string(text).ok_or_else(|| error_text(error, "listing the built-in nodes"))?;
    Ok(text.lines().map(str::to_string).collect())
}

/// `ReactiveSequence::EnableException` and `ReactiveFallback::EnableException` (process-wide).
pub(crate) fn set_reactive_exceptions(enable: bool) {
    // SAFETY: sets two static booleans of BT.CPP; nothing else.
    unsafe { policyc_btcpp_set_reactive_exceptions(c_int::from(enable)) }
}

/// What the trampolines reach through the loader's `context` pointer.
pub(crate) struct Context<'w> {
    /// `None` for a tree loaded only to be checked: any callback is then a failure.
    pub(crate) world: Option<&'w mut dyn ScriptedWorld>,
    /// The tick being executed (0-based), stamped on every event.
    pub(crate) tick: usize,
    pub(crate) events: Vec<Event>,
    /// A panic of the world, to re-raise once the loader has returned.
    pub(crate) panic: Option<Box<dyn Any + Send>>,
}

/// One tree loaded by BehaviorTree.CPP, with the context its nodes call back into.
pub(crate) struct Handle<'w> {
    tree: NonNull<RawTree>,
    context: NonNull<Context<'w>>,
}

/// Copy and free an error string of the loader.
fn take_string(text: *mut c_char) -> Option<String> {
    if text.is_null() {
        return None;
    }
    // SAFETY: the loader returns NUL-terminated strings it allocated, which we free once.
    let copy = unsafe { CStr::from_ptr(text) }.to_string_lossy().into_owned();
    unsafe { policyc_btcpp_string_free(text) };
    Some(copy)
}

fn error_text(error: *mut c_char, what: &str) -> String {
    take_string(error).unwrap_or_else(|| format!("{what} failed without a message"))
}

impl<'w> Handle<'w> {
    /// Load `xml`; with a world, its nodes call back into it, without one the tree is only
    /// checked (ticking it is an error).
    pub(crate) fn load(xml: &str, world: Option<&'w mut dyn ScriptedWorld>) -> Result<Handle<'w>, String> {
        let has_world = world.is_some();
        let context = Box::new(Context { world, tick: 0, events: Vec::new(), panic: None });
        let context = NonNull::from(Box::leak(context));
        let callbacks = Callbacks {
            context: context.as_ptr().cast(),
            condition: condition_trampoline,
            action_start: start_trampoline,
            action_running: running_trampoline,
            action_halted: halted_trampoline,
        };
        let table = if has_world { &callbacks as *const Callbacks } else { ptr::null() };
        let mut error = ptr::null_mut();
        // SAFETY: `xml` is valid for `len` bytes; the loader copies the callback table.
        let tree = unsafe { policyc_btcpp_load(xml.as_ptr().cast(), xml.len(), table, &mut error) };
        match NonNull::new(tree) {
            Some(tree) => Ok(Handle { tree, context }),
            None => {
                // SAFETY: the loader kept no pointer to a context it failed to use.
                drop(unsafe { Box::from_raw(context.as_ptr()) });
                Err(error_text(error, "loading the XML"))
            }
        }
    }

    /// The context, between calls into the loader (never while one runs).
    pub(crate) fn context(&mut self) -> &mut Context<'w> {
        // SAFETY: the context lives as long as the handle, and the loader only uses it during
        // the calls below, which hold `&mut self`.
        unsafe { self.context.as_mut() }
    }

    /// Re-raise a panic of the world kept during the last call.
    fn resume_panic(&mut self) {
        if let Some(payload) = self.context().panic.take() {
            std::panic::resume_unwind(payload);
        }
    }

    pub(crate) fn tick(&mut self) -> Result<Status, String> {
        let mut error = ptr::null_mut();
        // SAFETY: the tree is live; callbacks reach the context through the loader only now.
        let code = unsafe { policyc_btcpp_tick(self.tree.as_ptr(), &mut error) };
        self.resume_panic();
        match code {
            FALSE_OR_RUNNING => Ok(Status::Running),
            TRUE_OR_SUCCESS => Ok(Status::Success),
            FAILURE => Ok(Status::Failure),
            _ => Err(error_text(error, "ticking the tree")),
        }
    }

    pub(crate) fn halt(&mut self) -> Result<(), String> {
        let mut error = ptr::null_mut();
        // SAFETY: as for `tick`.
        let code = unsafe { policyc_btcpp_halt(self.tree.as_ptr(), &mut error) };
        self.resume_panic();
        if code == 0 {
            Ok(())
        } else {
            Err(error_text(error, "halting the tree"))
        }
    }

    pub(crate) fn outline(&self) -> Result<String, String> {
        let mut error = ptr::null_mut();
        // SAFETY: the tree is live; the outline calls no callback.
        let text = unsafe { policyc_btcpp_outline(self.tree.as_ptr(), &mut error) };
        take_string(text).ok_or_else(|| error_text(error, "printing the tree"))
    }

    pub(crate) fn node_count(&self) -> usize {
        // SAFETY: the tree is live.
        unsafe { policyc_btcpp_node_count(self.tree.as_ptr()) }
    }
}

impl Drop for Handle<'_> {
    fn drop(&mut self) {
        // SAFETY: the tree is freed first (halting it may still call back into the context),
        // then the context, each exactly once.
        unsafe {
            policyc_btcpp_free(self.tree.as_ptr());
            drop(Box::from_raw(self.context.as_ptr()));
        }
    }
}

/// The node's ID and its port values, as Rust strings.
///
/// # Safety
/// `id` is a NUL-terminated string and `args` points to `count` of them (the loader's
/// `call`), all valid for the duration of the callback.
unsafe fn read_call(id: *const c_char, args: *const *const c_char, count: usize) -> (String, Vec<String>) {
    let id = unsafe { CStr::from_ptr(id) }.to_string_lossy().into_owned();
    let args = if count == 0 {
        Vec::new()
    } else {
        unsafe { std::slice::from_raw_parts(args, count) }
            .iter()
            .map(|&arg| unsafe { CStr::from_ptr(arg) }.to_string_lossy().into_owned())
            .collect()
    };
    (id, args)
}

/// Run `body` on the world of `context` and encode its result; a panic is kept for later, and
/// once one is kept no further callback reaches the world.
///
/// # Safety
/// `context` is the pointer [`Handle::load`] gave the loader, and no other reference to the
/// context is live (the handle is inside a call into the loader).
unsafe fn with_world(
    context: *mut c_void,
    id: *const c_char,
    args: *const *const c_char,
    count: usize,
    body: impl FnOnce(&mut dyn ScriptedWorld, &mut Vec<Event>, usize, String, Vec<String>) -> c_int,
) -> c_int {
    let context = unsafe { &mut *context.cast::<Context<'_>>() };
    if context.panic.is_some() {
        return CALLBACK_FAILED;
    }
    let result = catch_unwind(AssertUnwindSafe(|| {
        let (id, args) = unsafe { read_call(id, args, count) };
        let Context { world, tick, events, .. } = &mut *context;
        match world {
            Some(world) => body(&mut **world, events, *tick, id, args),
            None => panic!("node {id} was ticked in a tree loaded only to be checked"),
        }
    }));
    match result {
        Ok(code) => code,
        Err(payload) => {
            context.panic = Some(payload);
            CALLBACK_FAILED
        }
    }
}

fn action_code(status: Status) -> c_int {
    match status {
        Status::Running => FALSE_OR_RUNNING,
        Status::Success => TRUE_OR_SUCCESS,
        Status::Failure => FAILURE,
    }
}

/// Log how an action's call ended, when it did.
fn log_end(events: &mut Vec<Event>, tick: usize, status: Status, name: &str, args: &[String]) {
    let kind = match status {
        Status::Running => return,
        Status::Success => EventKind::Success,
        Status::Failure => EventKind::Failure,
    };
    events.push(Event { tick, kind, name: name.to_string(), args: args.to_vec() });
}

unsafe extern "C" fn condition_trampoline(
    context: *mut c_void,
    id: *const c_char,
    args: *const *const c_char,
    count: usize,
) -> c_int {
    // SAFETY: called by the loader with the context of a live handle (see `with_world`).
    unsafe {
        with_world(context, id, args, count, |world, _, _, id, args| {
            if world.condition(&id, &args) {
                TRUE_OR_SUCCESS
            } else {
                FALSE_OR_RUNNING
            }
        })
    }
}

unsafe extern "C" fn start_trampoline(
    context: *mut c_void,
    id: *const c_char,
    args: *const *const c_char,
    count: usize,
) -> c_int {
    // SAFETY: as for `condition_trampoline`.
    unsafe {
        with_world(context, id, args, count, |world, events, tick, id, args| {
            events.push(Event { tick, kind: EventKind::Start, name: id.clone(), args: args.clone() });
            let status = world.start(&id, &args);
            log_end(events, tick, status, &id, &args);
            action_code(status)
        })
    }
}

unsafe extern "C" fn running_trampoline(
    context: *mut c_void,
    id: *const c_char,
    args: *const *const c_char,
    count: usize,
) -> c_int {
    // SAFETY: as for `condition_trampoline`.
    unsafe {
        with_world(context, id, args, count, |world, events, tick, id, args| {
            let status = world.running(&id, &args);
            log_end(events, tick, status, &id, &args);
            action_code(status)
        })
    }
}

unsafe extern "C" fn halted_trampoline(
    context: *mut c_void,
    id: *const c_char,
    args: *const *const c_char,
    count: usize,
) -> c_int {
    // SAFETY: as for `condition_trampoline`.
    unsafe {
        with_world(context, id, args, count, |world, events, tick, id, args| {
            world.halted(&id, &args);
            events.push(Event { tick, kind: EventKind::Halt, name: id, args });
            FALSE_OR_RUNNING
        })
    }
}

//! The product simulation: the spleen under a trainee's instruments,
//! stepped in real time.
//!
//! This room owns the laparoscopic instruments through their trocars, their
//! named roles (probe, grasper) and their contact, friction and grasp on the
//! tissue ([`instrument`]), the stepped spleen scene ([`spleen`]) in its
//! rapier3d rigid world ([`world`]), the trainee's controls ([`controls`])
//! and the default layout of ports and scope around the organ ([`layout`]),
//! which organ a scene simulates and how it is meshed ([`organ_source`]), the
//! exercise metrics ([`metrics`]) and the physics thread that steps the
//! scene against commands ([`runtime`]). It builds on [`crate::engine`] and
//! is drawn by [`crate::render`]; it never touches a window or a GPU.

pub mod controls;
pub mod instrument;
pub mod layout;
pub mod metrics;
pub mod organ_source;
pub mod runtime;
pub mod spleen;
pub mod world;

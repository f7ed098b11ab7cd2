//! The capture server: Socket.IO phone protocol, web app, storage in the recording layout, robot driving.

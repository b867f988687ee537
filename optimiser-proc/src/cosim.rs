//! The optimiser side of the lock-step protocol: one co-simulation run = stream the setpoints (bounded window
//! ahead of the robot), collect the TCP state and milling force of every step, close the run.
//! Generic over the transport, so the same code drives three processes over iceoryx2 or three threads.

use std::time::Duration;

use ipc_types::{
    Control, ControlKind, CosimError, Endpoint, Message, MillingForce, Phase, ReadyReport, Role,
    Setpoint, StatusKind, TcpState, Transport, DEFAULT_SETPOINT_WINDOW,
};

/// A connected co-simulation seen from the optimiser.
pub struct Cosim<T: Transport> {
    ep: Endpoint<T>,
    /// What the robot and the cutter reported with their Ready answers.
    reports: [ReadyReport; 2],
    window: u64,
    next_run_id: u64,
    /// Whether the runs share the cores with other process sets (`Control::shared`).
    shared: bool,
}

impl<T: Transport> Cosim<T> {
    /// Handshake with the robot and the cutter; each has checked the job it owns by then (a refusal is
    /// [`CosimError::PeerRejected`]).
    pub fn connect(mut ep: Endpoint<T>) -> Result<Self, CosimError> {
        let reports = ep.handshake(Duration::from_millis(50))?;
        Ok(Self {
            ep,
            reports,
            window: DEFAULT_SETPOINT_WINDOW,
            next_run_id: 1,
            shared: false,
        })
    }

    /// The reports of the robot's and the cutter's checks of the job, in that order.
    pub fn reports(&self) -> &[ReadyReport; 2] {
        &self.reports
    }

    /// The cutter's nominal engagement [s_in, s_out, depth] (m), if it reported one.
    pub fn engagement(&self) -> Option<[f64; 3]> {
        self.reports[1].engagement
    }

    /// The endpoint (for aborts on failure).
    pub fn endpoint(&mut self) -> &mut Endpoint<T> {
        &mut self.ep
    }

    /// Run `steps` setpoints (step indices 0..n, times n·dt) from the initial state (stock and robot reset),
    /// drawn from an iterator as the window ahead of the robot needs them, each step's TCP state and milling force
    /// handed to `on_step` as it completes: a run of any length in bounded memory. Returns the run id.
    pub fn run_streamed(
        &mut self,
        steps: u64,
        dt: f64,
        setpoints: impl Iterator<Item = Setpoint>,
        on_step: impl FnMut(u64, &TcpState, &MillingForce),
    ) -> Result<u64, CosimError> {
        self.run_from(0, true, steps, dt, setpoints, on_step)
    }

    /// Tell the peers whether the next runs share the machine's cores with other process sets
    /// (`Control::shared`: they then wait without spinning). Only the timing depends on it.
    pub fn set_shared(&mut self, shared: bool) {
        self.shared = shared;
    }

    /// Whether both peers save and restore checkpoints (their Ready reports).
    pub fn checkpoints(&self) -> bool {
        self.reports.iter().all(|r| r.checkpoints)
    }

    /// Make both peers keep a copy of their complete state under `id` (between runs).
    pub fn save(&mut self, id: u64) -> Result<(), CosimError> {
        self.checkpoint(ControlKind::Save, StatusKind::Saved, id)
    }

    /// Make both peers restore the state saved under `id`; the next run continues from it
    /// ([`Cosim::run_from`] with `reset` false and `first_step` the step after the saved state's last one).
    pub fn restore(&mut self, id: u64) -> Result<(), CosimError> {
        self.checkpoint(ControlKind::Restore, StatusKind::Restored, id)
    }

    fn checkpoint(
        &mut self,
        kind: ControlKind,
        answer: StatusKind,
        id: u64,
    ) -> Result<(), CosimError> {
        let c = Control {
            header: self.ep.header(0, 0.0),
            kind: kind as u32,
            steps: id,
            ..Default::default()
        };
        self.ep.send(&Message::Control(c))?;
        for peer in [Role::Robot, Role::Cutter] {
            let st = self.ep.recv_status(peer, answer, Phase::Run)?;
            if st.steps_done != id {
                return Err(CosimError::Protocol {
                    peer,
                    step: 0,
                    reason: format!("answered checkpoint {} for checkpoint {id}", st.steps_done),
                });
            }
        }
        Ok(())
    }

    /// A run of `steps` steps numbered from `first_step` (times as the setpoints carry them): from the initial
    /// state (`reset`), or continuing the peers' current state — where the last run ended, or a restored
    /// checkpoint — whose next step must be `first_step`. Returns the run id.
    pub fn run_from(
        &mut self,
        first_step: u64,
        reset: bool,
        steps: u64,
        dt: f64,
        mut setpoints: impl Iterator<Item = Setpoint>,
        mut on_step: impl FnMut(u64, &TcpState, &MillingForce),
    ) -> Result<u64, CosimError> {
        let run_id = self.next_run_id;
        self.next_run_id += 1;
        let ep = &mut self.ep;
        ep.begin_run(run_id);
        let start = Control {
            header: ep.header(first_step, 0.0),
            kind: ControlKind::RunStart as u32,
            reset: u32::from(reset),
            steps,
            dt,
            shared: u32::from(self.shared),
            ..Default::default()
        };
        ep.send(&Message::Control(start))?;
        let mut sent = 0u64;
        let mut send_upto = |ep: &mut Endpoint<T>, upto: u64| -> Result<(), CosimError> {
            while sent < steps && sent <= upto {
                let Some(mut sp) = setpoints.next() else {
                    return Err(CosimError::Protocol {
                        peer: Role::Optimiser,
                        step: sent,
                        reason: format!("the setpoints ran out at step {sent} of {steps}"),
                    });
                };
                sp.header = ep.header(first_step + sent, sp.header.time);
                ep.send(&Message::Setpoint(sp))?;
                sent += 1;
            }
            Ok(())
        };
        send_upto(ep, self.window)?;
        for i in 0..steps {
            let n = first_step + i;
            let tcp = ep.recv_tcp(n)?;
            send_upto(ep, i + 1 + self.window)?;
            let f = ep.recv_force(n)?;
            on_step(n, &tcp, &f);
        }
        let end = Control {
            header: ep.header(first_step + steps, 0.0),
            kind: ControlKind::RunEnd as u32,
            ..Default::default()
        };
        ep.send(&Message::Control(end))?;
        for peer in [Role::Robot, Role::Cutter] {
            let st = ep.recv_status(peer, StatusKind::RunDone, Phase::Run)?;
            if st.steps_done != steps {
                return Err(CosimError::Protocol {
                    peer,
                    step: st.steps_done,
                    reason: format!("acknowledged {} steps of a {steps}-step run", st.steps_done),
                });
            }
        }
        Ok(run_id)
    }

    /// Between runs: a Hello, answered by both peers with their Ready report again — that the optimiser is still
    /// there, for a set left idle longer than its peers' idle deadline (a helper set while the first set runs a
    /// long program).
    pub fn keep_alive(&mut self) -> Result<(), CosimError> {
        let c = Control {
            header: self.ep.header(0, 0.0),
            kind: ControlKind::Hello as u32,
            ..Default::default()
        };
        self.ep.send(&Message::Control(c))?;
        for peer in [Role::Robot, Role::Cutter] {
            self.ep.recv_status(peer, StatusKind::Ready, Phase::Run)?;
        }
        Ok(())
    }

    /// Tell the peers to exit cleanly.
    pub fn shutdown(mut self) -> Result<(), CosimError> {
        let c = Control {
            header: self.ep.header(0, 0.0),
            kind: ControlKind::Shutdown as u32,
            ..Default::default()
        };
        self.ep.send(&Message::Control(c))
    }
}

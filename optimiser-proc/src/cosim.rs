//! The optimiser side of the lock-step protocol: one co-simulation run = stream the setpoints (bounded window
//! ahead of the robot), collect the TCP state and milling force of every step, close the run.
//! Generic over the transport, so the same code drives three processes over iceoryx2 or three threads.

use std::time::Duration;

use ipc_types::{
    Control, ControlKind, CosimError, Endpoint, Message, MillingForce, Phase, ReadyReport, Role,
    Setpoint, StatusKind, TcpState, Transport, DEFAULT_SETPOINT_WINDOW,
};

/// What one run produced, step by step.
#[derive(Debug, Clone, Default)]
pub struct RunTrace {
    /// Run id.
    pub run_id: u64,
    /// Actual TCP state per step.
    pub tcp: Vec<TcpState>,
    /// Milling force per step.
    pub force: Vec<MillingForce>,
}

/// A connected co-simulation seen from the optimiser.
pub struct Cosim<T: Transport> {
    ep: Endpoint<T>,
    /// What the robot and the cutter reported with their Ready answers.
    reports: [ReadyReport; 2],
    window: u64,
    next_run_id: u64,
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

    /// Run the setpoints (step indices 0..n, times n·dt) from the initial state (stock and robot reset).
    /// `on_step` is called after each step (progress reporting).
    pub fn run(
        &mut self,
        setpoints: &[Setpoint],
        dt: f64,
        mut on_step: impl FnMut(u64),
    ) -> Result<RunTrace, CosimError> {
        let run_id = self.next_run_id;
        self.next_run_id += 1;
        let ep = &mut self.ep;
        ep.begin_run(run_id);
        let steps = setpoints.len() as u64;
        let start = Control {
            header: ep.header(0, 0.0),
            kind: ControlKind::RunStart as u32,
            reset: 1,
            steps,
            dt,
        };
        ep.send(&Message::Control(start))?;
        let mut sent = 0u64;
        let send_upto =
            |ep: &mut Endpoint<T>, sent: &mut u64, upto: u64| -> Result<(), CosimError> {
                while *sent < steps && *sent <= upto {
                    let mut sp = setpoints[*sent as usize];
                    sp.header = ep.header(*sent, sp.header.time);
                    ep.send(&Message::Setpoint(sp))?;
                    *sent += 1;
                }
                Ok(())
            };
        send_upto(ep, &mut sent, self.window)?;
        let mut trace = RunTrace {
            run_id,
            tcp: Vec::with_capacity(steps as usize),
            force: Vec::with_capacity(steps as usize),
        };
        for n in 0..steps {
            let tcp = ep.recv_tcp(n)?;
            send_upto(ep, &mut sent, n + 1 + self.window)?;
            let f = ep.recv_force(n)?;
            trace.tcp.push(tcp);
            trace.force.push(f);
            on_step(n);
        }
        let end = Control {
            header: ep.header(steps, 0.0),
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
        Ok(trace)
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

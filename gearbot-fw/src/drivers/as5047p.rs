//! AS5047P-style 14-bit magnetic absolute encoder on SPI (mode 1, 16-bit
//! frames, chip select released between frames).
//!
//! Command frame: bit 15 even parity over bits 0..=14, bit 14 R/W (1 =
//! read), bits 0..=13 register address. Response frame: bit 15 even parity
//! over all 16 bits, bit 14 error flag (EF), bits 0..=13 data. The response
//! to a command arrives in the *next* frame, so [`As5047p::read_angle`]
//! sends the read command for `ANGLECOM` (0x3FFF, frame `0xFFFF`) twice,
//! each in its own [`SpiDevice::transaction`], and decodes the second reply:
//! the angle is at most one frame old.

use crate::hal::{MotorEncoder, SensorError, SensorErrorKind};
use embedded_hal::spi::{Error as _, SpiDevice};

/// `ANGLECOM`: the dynamic-angle-error-compensated angle.
pub const ANGLECOM: u16 = 0x3FFF;
/// `ERRFL`: the error register (reading it clears the error flag).
pub const ERRFL: u16 = 0x0001;
/// `NOP`.
pub const NOP: u16 = 0x0000;
/// Counts per turn (14 bits).
pub const COUNTS_PER_REV: u32 = 1 << 14;

const RW_READ: u16 = 1 << 14;
const PARITY: u16 = 1 << 15;
const ERROR_FLAG: u16 = 1 << 14;
const DATA: u16 = 0x3FFF;

/// The read command frame for register `address`, with its parity bit.
pub const fn read_command(address: u16) -> u16 {
    let frame = (address & DATA) | RW_READ;
    if frame.count_ones() % 2 == 1 {
        frame | PARITY
    } else {
        frame
    }
}

/// Errors of [`As5047p`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum As5047pError {
    /// The SPI device failed; its error kind is kept.
    Spi(embedded_hal::spi::ErrorKind),
    /// The response's parity bit is wrong (`frame` as received).
    Parity {
        /// The received frame.
        frame: u16,
    },
    /// The device set its error flag (the previous command was bad, or a
    /// magnetic-field / CORDIC fault); read [`ERRFL`] with
    /// [`As5047p::clear_errors`].
    ErrorFlag {
        /// The received frame.
        frame: u16,
    },
}

impl SensorError for As5047pError {
    fn kind(&self) -> SensorErrorKind {
        match self {
            As5047pError::Spi(_) => SensorErrorKind::Bus,
            As5047pError::Parity { .. } => SensorErrorKind::Parity,
            As5047pError::ErrorFlag { .. } => SensorErrorKind::ErrorFlag,
        }
    }
}

/// Checks a response frame; returns its 14 data bits.
///
/// # Errors
/// [`As5047pError::Parity`] first (a corrupted frame's flag means nothing),
/// then [`As5047pError::ErrorFlag`].
pub fn decode(frame: u16) -> Result<u16, As5047pError> {
    if frame.count_ones() % 2 != 0 {
        return Err(As5047pError::Parity { frame });
    }
    if frame & ERROR_FLAG != 0 {
        return Err(As5047pError::ErrorFlag { frame });
    }
    Ok(frame & DATA)
}

/// An AS5047P on an [`SpiDevice`] with 16-bit words.
#[derive(Debug)]
pub struct As5047p<S> {
    spi: S,
}

impl<S: SpiDevice<u16>> As5047p<S> {
    /// Wraps the device (which owns the chip select).
    pub fn new(spi: S) -> Self {
        Self { spi }
    }

    fn frame(&mut self, command: u16) -> Result<u16, As5047pError> {
        let mut buf = [command];
        self.spi
            .transfer_in_place(&mut buf)
            .map_err(|e| As5047pError::Spi(e.kind()))?;
        Ok(buf[0])
    }

    /// Reads register `address` (two frames: command, then `NOP` to fetch
    /// the reply).
    ///
    /// # Errors
    /// See [`decode`]; SPI failures as [`As5047pError::Spi`].
    pub fn read_register(&mut self, address: u16) -> Result<u16, As5047pError> {
        self.frame(read_command(address))?;
        decode(self.frame(read_command(NOP))?)
    }

    /// The angle, `0 .. 16384` counts per turn (two frames, see the module
    /// docs).
    ///
    /// # Errors
    /// See [`decode`]; SPI failures as [`As5047pError::Spi`].
    pub fn read_angle(&mut self) -> Result<u16, As5047pError> {
        let cmd = read_command(ANGLECOM);
        self.frame(cmd)?;
        decode(self.frame(cmd)?)
    }

    /// Reads (and so clears) the error register `ERRFL`: bit 0 framing
    /// error, bit 1 invalid command, bit 2 parity error.
    ///
    /// # Errors
    /// As [`read_register`](Self::read_register).
    pub fn clear_errors(&mut self) -> Result<u16, As5047pError> {
        self.read_register(ERRFL)
    }

    /// Gives the SPI device back.
    pub fn release(self) -> S {
        self.spi
    }
}

impl<S: SpiDevice<u16>> MotorEncoder for As5047p<S> {
    type Error = As5047pError;

    fn raw_bits(&self) -> u32 {
        14
    }

    fn read_raw(&mut self) -> Result<u32, Self::Error> {
        self.read_angle().map(u32::from)
    }
}

impl core::fmt::Display for As5047pError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            As5047pError::Spi(k) => write!(f, "AS5047P: SPI error {k:?}"),
            As5047pError::Parity { frame } => write!(f, "AS5047P: parity error in {frame:#06x}"),
            As5047pError::ErrorFlag { frame } => write!(f, "AS5047P: error flag in {frame:#06x}"),
        }
    }
}
impl core::error::Error for As5047pError {}

#[cfg(feature = "defmt")]
impl defmt::Format for As5047pError {
    fn format(&self, f: defmt::Formatter<'_>) {
        use embedded_hal::spi::ErrorKind as K;
        match self {
            As5047pError::Spi(k) => {
                let name = match k {
                    K::Overrun => "overrun",
                    K::ModeFault => "mode fault",
                    K::FrameFormat => "frame format",
                    K::ChipSelectFault => "chip select fault",
                    _ => "other",
                };
                defmt::write!(f, "AS5047P: SPI error ({=str})", name)
            }
            As5047pError::Parity { frame } => {
                defmt::write!(f, "AS5047P: parity error in {=u16:#x}", frame)
            }
            As5047pError::ErrorFlag { frame } => {
                defmt::write!(f, "AS5047P: error flag in {=u16:#x}", frame)
            }
        }
    }
}

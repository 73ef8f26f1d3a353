/*---------------------------------------------------------------------------*\
  erosim: payloads of the exchange protocol's frames (see PROTOCOL.md here)
\*---------------------------------------------------------------------------*/

#include "couplerMessages.H"
#include "error.H"

#include <cmath>
#include <cstring>

// * * * * * * * * * * * * * * * * Helpers * * * * * * * * * * * * * * * * * //

namespace
{
    // The protocol is little-endian; so is every machine OpenFOAM v1912 targets here.
    static_assert(sizeof(double) == 8, "float64 expected");

    //- The protocol's largest payload [bytes] (PROTOCOL.md)
    constexpr uint64_t protocolMaxPayload = uint64_t(1) << 31;

    //- Bytes of the MARKERS fields before the arrays: n, window_steps, time
    constexpr uint64_t markersHead = 4 + 4 + 8;

    //- Bytes per marker: position, velocity (3 float64 each), volume, active
    constexpr uint64_t markerBytes = 24 + 24 + 8 + 4;

    //- "nan", "inf" or "-inf" of a non-finite number, for messages
    std::string nonFinite(const double v)
    {
        return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
    }

    //- payloadError at the first non-finite component of v
    void checkFinite(const Foam::UList<Foam::vector>& v, const char* what)
    {
        forAll(v, l)
        {
            for (Foam::direction d = 0; d < 3; ++d)
            {
                if (!std::isfinite(v[l][d]))
                {
                    throw Foam::ibm::payloadError
                    (
                        std::string("MARKERS payload: the ") + what + " of marker "
                      + std::to_string(l) + " has the component " + nonFinite(v[l][d])
                      + " (expected finite numbers)"
                    );
                }
            }
        }
    }
}


// * * * * * * * * * * * * * * * payloadWriter  * * * * * * * * * * * * * * //

void Foam::ibm::payloadWriter::put(int32_t v)
{
    const char* p = reinterpret_cast<const char*>(&v);
    bytes_.insert(bytes_.end(), p, p + 4);
}


void Foam::ibm::payloadWriter::put(double v)
{
    const char* p = reinterpret_cast<const char*>(&v);
    bytes_.insert(bytes_.end(), p, p + 8);
}


void Foam::ibm::payloadWriter::put(const vector& v)
{
    put(double(v.x())); put(double(v.y())); put(double(v.z()));
}


void Foam::ibm::payloadWriter::put(const UList<vector>& v)
{
    const char* p = reinterpret_cast<const char*>(v.cdata());
    bytes_.insert(bytes_.end(), p, p + 24*v.size());
}


void Foam::ibm::payloadWriter::putText(const std::string& s)
{
    bytes_.insert(bytes_.end(), s.begin(), s.end());
}


// * * * * * * * * * * * * * * * payloadReader  * * * * * * * * * * * * * * //

Foam::ibm::payloadReader::payloadReader
(
    const std::vector<char>& bytes,
    const char* what
)
:
    bytes_(bytes),
    pos_(0),
    what_(what)
{}


const char* Foam::ibm::payloadReader::take(size_t n)
{
    if (n > bytes_.size() - pos_)
    {
        throw payloadError
        (
            std::string(what_) + " payload too short: needed " + std::to_string(pos_ + n)
          + " bytes, got " + std::to_string(bytes_.size())
        );
    }
    const char* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
}


int32_t Foam::ibm::payloadReader::getInt()
{
    int32_t v; std::memcpy(&v, take(4), 4); return v;
}


double Foam::ibm::payloadReader::getDouble()
{
    double v; std::memcpy(&v, take(8), 8); return v;
}


void Foam::ibm::payloadReader::get(UList<vector>& v)
{
    // A vector is three contiguous doubles (no virtual members, no padding)
    static_assert(sizeof(vector) == 24, "vector of three float64 expected");
    std::memcpy(static_cast<void*>(v.data()), take(24*v.size()), 24*v.size());
}


void Foam::ibm::payloadReader::get(UList<scalar>& v)
{
    std::memcpy(v.data(), take(8*v.size()), 8*v.size());
}


void Foam::ibm::payloadReader::get(UList<label>& v)
{
    static_assert(sizeof(label) == 4, "erosim expects 32-bit labels (WM_LABEL_SIZE=32)");
    std::memcpy(v.data(), take(4*v.size()), 4*v.size());
}


void Foam::ibm::payloadReader::checkEnd() const
{
    if (pos_ != bytes_.size())
    {
        throw payloadError
        (
            std::string(what_) + " payload has " + std::to_string(bytes_.size())
          + " bytes, expected " + std::to_string(pos_)
        );
    }
}


// * * * * * * * * * * * * * * * * * Messages  * * * * * * * * * * * * * * * //

std::vector<char> Foam::ibm::helloMessage::encode() const
{
    payloadWriter out;
    out.put(role);
    out.put(ranks);
    out.put(time);
    out.putText(name);
    return out.release();
}


uint64_t Foam::ibm::markersMessage::payloadSize(uint64_t n)
{
    return markersHead + markerBytes*n;
}


Foam::label Foam::ibm::markersMessage::maxCount()
{
    return label((protocolMaxPayload - markersHead)/markerBytes);
}


Foam::ibm::markersMessage Foam::ibm::markersMessage::decode
(
    const std::vector<char>& payload,
    const label maxMarkers
)
{
    payloadReader in(payload, "MARKERS");
    const label n = in.getInt();
    markersMessage m;
    m.windowSteps = in.getInt();
    m.time = in.getDouble();
    if (n < 0 || m.windowSteps < 1)
    {
        throw payloadError
        (
            "MARKERS payload announces " + std::to_string(n) + " markers and a window of "
          + std::to_string(m.windowSteps) + " steps: expected n >= 0 and at least 1 step"
        );
    }
    if (n > maxMarkers)
    {
        throw payloadError
        (
            "MARKERS payload announces " + std::to_string(n) + " markers, more than the "
          + std::to_string(maxMarkers) + " this fluid accepts"
        );
    }
    // The size the count implies, checked before the arrays are allocated
    if (payload.size() != payloadSize(uint64_t(n)))
    {
        throw payloadError
        (
            "MARKERS payload has " + std::to_string(payload.size()) + " bytes; "
          + std::to_string(n) + " markers take " + std::to_string(payloadSize(uint64_t(n)))
        );
    }
    if (!std::isfinite(m.time))
    {
        throw payloadError("MARKERS payload: the time is " + nonFinite(m.time));
    }
    m.positions.setSize(n);
    m.velocities.setSize(n);
    m.volumes.setSize(n);
    m.active.setSize(n);
    in.get(m.positions);
    in.get(m.velocities);
    in.get(m.volumes);
    in.get(m.active);
    in.checkEnd();
    // A NaN position would send the stencil search outside its lattice: refuse any
    // non-finite number (the checks read the values and change none)
    checkFinite(m.positions, "position");
    checkFinite(m.velocities, "velocity");
    forAll(m.volumes, l)
    {
        if (!std::isfinite(m.volumes[l]))
        {
            throw payloadError
            (
                "MARKERS payload: the volume of marker " + std::to_string(l) + " is "
              + nonFinite(m.volumes[l]) + " (expected finite numbers)"
            );
        }
    }
    return m;
}


void Foam::ibm::markersMessage::checkBounds
(
    const boundBox& region,
    const scalar maxVolume
) const
{
    const char* axis = "xyz";
    forAll(positions, l)
    {
        for (direction d = 0; d < 3; ++d)
        {
            const scalar x = positions[l][d];
            if (x < region.min()[d] || x > region.max()[d])
            {
                throw payloadError
                (
                    "MARKERS payload: marker " + std::to_string(l) + " lies at "
                  + axis[d] + " = " + std::string(Foam::name(x)) + ", outside "
                  + std::string(Foam::name(region.min()[d])) + " to "
                  + std::string(Foam::name(region.max()[d]))
                  + " (the mesh's box grown by its size)"
                );
            }
            const scalar u = velocities[l][d];
            if (u > maxSpeed || u < -maxSpeed)
            {
                throw payloadError
                (
                    "MARKERS payload: marker " + std::to_string(l) + " moves at "
                  + axis[d] + " velocity " + std::string(Foam::name(u))
                  + " U0, faster than the " + std::string(Foam::name(maxSpeed))
                  + " a plate can"
                );
            }
        }
        if (volumes[l] < 0 || volumes[l] > maxVolume)
        {
            throw payloadError
            (
                "MARKERS payload: marker " + std::to_string(l) + " has the volume "
              + std::string(Foam::name(volumes[l])) + " (expected 0 to "
              + std::string(Foam::name(maxVolume)) + ", the mesh's volume)"
            );
        }
    }
}


// * * * * * * * * * * * * * * * markersReceiver  * * * * * * * * * * * * * //

Foam::ibm::markersReceiver::markersReceiver
(
    const label maxMarkers,
    const std::string& reason,
    const boundBox& region,
    const scalar maxVolume
)
:
    maxMarkers_(min(maxMarkers, markersMessage::maxCount())),
    reason_(reason),
    region_(region),
    maxVolume_(maxVolume),
    first_(true)
{}


void Foam::ibm::markersReceiver::bound(couplerLink& link) const
{
    link.setMaxPayload
    (
        markersMessage::payloadSize(uint64_t(maxMarkers_)),
        std::to_string(maxMarkers_) + " markers, " + reason_
    );
}


bool Foam::ibm::markersReceiver::receive
(
    couplerLink& link,
    markersMessage& markers
)
{
    std::vector<char> payload;
    const uint32_t kind = link.receive(payload);
    if (kind == STOP)
    {
        if (!payload.empty())
        {
            link.fail
            (
                "STOP " + link.lastFrame() + " carries " + std::to_string(payload.size())
              + " payload bytes; STOP is empty"
            );
        }
        return false;
    }
    if (kind != MARKERS)
    {
        link.fail
        (
            std::string("expected MARKERS or STOP from the coupler, received ")
          + kindName(kind) + " (" + link.lastFrame() + ")"
        );
    }
    try
    {
        markersMessage decoded(markersMessage::decode(payload, maxMarkers_));
        decoded.checkBounds(region_, maxVolume_);
        markers.windowSteps = decoded.windowSteps;
        markers.time = decoded.time;
        markers.positions.transfer(decoded.positions);
        markers.velocities.transfer(decoded.velocities);
        markers.volumes.transfer(decoded.volumes);
        markers.active.transfer(decoded.active);
    }
    catch (const payloadError& refused)
    {
        link.fail(link.lastFrame() + ": " + refused.what());
    }
    if (first_ && markers.positions.size())
    {
        // The coupler's marker set keeps its size: no later window may bring more
        first_ = false;
        maxMarkers_ = markers.positions.size();
        reason_ = "as many as the first window's";
        bound(link);
    }
    return true;
}


std::vector<char> Foam::ibm::forcesMessage::encode() const
{
    payloadWriter out;
    out.put(int32_t(forces.size()));
    out.put(int32_t(steps));
    out.put(int32_t(lastWindow));  // 1: the last window, BYE follows
    out.put(int32_t(0));           // reserved
    out.put(time);
    out.put(windowDuration);
    out.put(total);
    out.put(residual);
    out.put(baseDrag);
    out.put(forces);
    return out.release();
}


// ************************************************************************* //

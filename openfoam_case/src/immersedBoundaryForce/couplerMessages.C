/*---------------------------------------------------------------------------*\
  erosim: payloads of the exchange protocol's frames (see PROTOCOL.md here)
\*---------------------------------------------------------------------------*/

#include "couplerMessages.H"
#include "error.H"

#include <cstring>

// * * * * * * * * * * * * * * * * Helpers * * * * * * * * * * * * * * * * * //

namespace
{
    // The protocol is little-endian; so is every machine OpenFOAM v1912 targets here.
    static_assert(sizeof(double) == 8, "float64 expected");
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
    if (pos_ + n > bytes_.size())
    {
        FatalErrorInFunction
            << "erosim exchange: " << what_ << " payload too short: needed "
            << (pos_ + n) << " bytes, got " << bytes_.size()
            << exit(FatalError);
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
        FatalErrorInFunction
            << "erosim exchange: " << what_ << " payload has "
            << bytes_.size() << " bytes, expected " << pos_
            << exit(FatalError);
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


Foam::ibm::markersMessage Foam::ibm::markersMessage::decode
(
    const std::vector<char>& payload
)
{
    payloadReader in(payload, "MARKERS");
    const label n = in.getInt();
    markersMessage m;
    m.windowSteps = in.getInt();
    m.time = in.getDouble();
    if (n < 0 || m.windowSteps < 1)
    {
        FatalErrorInFunction
            << "MARKERS with " << n << " markers and a window of " << m.windowSteps
            << " steps: expected n >= 0 and at least 1 step" << exit(FatalError);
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
    return m;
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
    out.put(forces);
    return out.release();
}


// ************************************************************************* //

/*---------------------------------------------------------------------------*\
  erosim: immersed-boundary force for pimpleFoam (OpenFOAM v1912)
\*---------------------------------------------------------------------------*/

#include "immersedBoundaryForce.H"
#include "fvMatrices.H"
#include "fvcGrad.H"
#include "addToRunTimeSelectionTable.H"
#include "OSspecific.H"

#include <fstream>
#include <iterator>
#include <cmath>

// * * * * * * * * * * * * * * Static Data Members * * * * * * * * * * * * * //

namespace Foam
{
namespace fv
{
    defineTypeNameAndDebug(immersedBoundaryForce, 0);
    addToRunTimeSelectionTable(option, immersedBoundaryForce, dictionary);
}
}


// * * * * * * * * * * * * * Private Member Functions  * * * * * * * * * * * //

Foam::scalar Foam::fv::immersedBoundaryForce::kernel(const scalar r)
{
    // Roma, Peskin & Berger (1999), SPEC.md section 4
    const scalar a = mag(r);
    if (a <= 0.5)
    {
        return (1.0 + Foam::sqrt(1.0 - 3.0*a*a))/3.0;
    }
    if (a <= 1.5)
    {
        return (5.0 - 3.0*a - Foam::sqrt(max(0.0, 1.0 - 3.0*sqr(1.0 - a))))/6.0;
    }
    return 0.0;
}


void Foam::fv::immersedBoundaryForce::setMarkers(const std::vector<char>& payload)
{
    ibm::payloadReader in(payload, "MARKERS");
    const label n = in.getInt();
    const label steps = in.getInt();
    in.getDouble();  // time stamp of the sender, informative
    if (n < 0 || steps < 1)
    {
        FatalErrorInFunction
            << "MARKERS with " << n << " markers and a window of " << steps
            << " steps: expected n >= 0 and at least 1 step" << exit(FatalError);
    }
    X0_.setSize(n);
    Um_.setSize(n);
    dVm_.setSize(n);
    active_.setSize(n);
    in.get(X0_);
    in.get(Um_);
    in.get(dVm_);
    in.get(active_);
    in.checkEnd();
    windowSteps_ = steps;
}


void Foam::fv::immersedBoundaryForce::readMarkerFile()
{
    if (Pstream::master())
    {
        const fileName path(mesh_.time().globalPath()/markerFile_);
        std::ifstream file(path.c_str(), std::ios::binary);
        if (!file)
        {
            FatalErrorInFunction
                << "cannot read markerFile " << path
                << " (write it with erosim case, or coupler.protocol.write_marker_file)"
                << exit(FatalError);
        }
        std::vector<char> payload
        (
            (std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>()
        );
        setMarkers(payload);
    }
    Pstream::scatter(X0_);
    Pstream::scatter(Um_);
    Pstream::scatter(dVm_);
    Pstream::scatter(active_);
    Pstream::scatter(windowSteps_);
}


void Foam::fv::immersedBoundaryForce::exchange(bool withForces)
{
    const scalar t = mesh_.time().value();
    const scalar dt = mesh_.time().deltaTValue();
    label stop = 0;
    if (Pstream::master())
    {
        if (withForces)
        {
            sendForces(false, t - dt);
        }
        std::vector<char> payload;
        const uint32_t kind = channel_->receive(payload);
        if (kind == ibm::MARKERS)
        {
            setMarkers(payload);
        }
        else if (kind == ibm::STOP)
        {
            stop = 1;
        }
        else
        {
            channel_->fail
            (
                std::string("expected MARKERS or STOP, received ") + ibm::kindName(kind)
            );
        }
    }
    Pstream::scatter(stop);
    if (stop)
    {
        Info<< name_ << ": STOP from the coupler; writing and ending after this step"
            << endl;
        mesh_.time().stopAt(Time::stopAtControls::saWriteNow);
        markerSource_ = "stopped";
    }
    else
    {
        Pstream::scatter(X0_);
        Pstream::scatter(Um_);
        Pstream::scatter(dVm_);
        Pstream::scatter(active_);
        Pstream::scatter(windowSteps_);
    }
    windowStart_ = t - dt;
    stepInWindow_ = 0;
    windowForce_.setSize(X0_.size());
    windowForce_ = Zero;
    windowTime_ = 0;
    windowResidual_ = 0;
}


void Foam::fv::immersedBoundaryForce::beginStep()
{
    const label timeIndex = mesh_.time().timeIndex();
    if (timeIndex == lastTimeIndex_)
    {
        return;  // another outer corrector of the same step
    }
    if (lastTimeIndex_ >= 0 && stepForce_.size() == windowForce_.size())
    {
        const scalar dtPrev = mesh_.time().deltaT0Value();
        windowForce_ += stepForce_*dtPrev;
        windowTime_ += dtPrev;
        windowResidual_ = max(windowResidual_, stepResidual_);
        ++stepInWindow_;
    }
    if
    (
        markerSource_ == "coupler"
     && (lastTimeIndex_ < 0 || stepInWindow_ >= windowSteps_)
    )
    {
        exchange(lastTimeIndex_ >= 0);
    }
    else if (lastTimeIndex_ < 0)
    {
        windowStart_ = mesh_.time().value() - mesh_.time().deltaTValue();
        windowForce_.setSize(X0_.size(), Zero);
    }
    lastTimeIndex_ = timeIndex;
}


Foam::tmp<Foam::vectorField> Foam::fv::immersedBoundaryForce::positions() const
{
    const scalar t = mesh_.time().value();
    tmp<vectorField> tX(new vectorField(X0_ + Um_*(t - windowStart_)));
    vectorField& X = tX.ref();
    for (direction d = 0; d < 3; ++d)
    {
        if (!periodic_[d] || nCells_[d] <= 0) continue;
        const scalar L = nCells_[d]*dx_;
        forAll(X, l)
        {
            scalar s = X[l][d] - origin_[d];
            s -= L*std::floor(s/L);
            X[l][d] = origin_[d] + s;
        }
    }
    return tX;
}


void Foam::fv::immersedBoundaryForce::checkLattice(const vectorField& X)
{
    // Bounding box of the active markers
    boundBox markers;
    forAll(X, l)
    {
        if (active_[l]) markers.add(X[l]);
    }
    if (markers.empty())
    {
        return;
    }
    if (dx_ > 0)
    {
        boundBox need(markers.min() - vector::one*2*dx_, markers.max() + vector::one*2*dx_);
        if (checkedBox_.contains(need.min()) && checkedBox_.contains(need.max()))
        {
            return;
        }
    }

    const boundBox meshBox(mesh_.points(), true);
    origin_ = meshBox.min();
    const scalar margin = 3*Foam::cbrt(gMax(mesh_.V().field()));
    point lo(markers.min() - vector::one*margin), hi(markers.max() + vector::one*margin);
    for (direction d = 0; d < 3; ++d)
    {
        if (periodic_[d])
        {
            lo[d] = meshBox.min()[d] - margin;
            hi[d] = meshBox.max()[d] + margin;
        }
    }
    const boundBox region(lo, hi);

    // Every cell whose centre is in the region must be a cube of one size
    const vectorField& C = mesh_.C().primitiveField();
    const labelListList& cellPoints = mesh_.cellPoints();
    DynamicList<label> cells;
    scalar hMin = GREAT, hMax = 0;
    label bad = -1;
    vector badSize(Zero);
    forAll(C, celli)
    {
        if (!region.contains(C[celli])) continue;
        cells.append(celli);
        const boundBox cb(mesh_.points(), cellPoints[celli], false);
        const vector s(cb.span());
        const scalar h = cmptMax(s), hl = cmptMin(s);
        const scalar vol = mesh_.V()[celli];
        if ((h - hl) > 1e-6*h || mag(vol - h*h*h) > 1e-6*vol)
        {
            bad = celli;
            badSize = s;
        }
        hMin = min(hMin, hl);
        hMax = max(hMax, h);
    }
    reduce(hMin, minOp<scalar>());
    reduce(hMax, maxOp<scalar>());
    label anyBad = (bad >= 0);
    reduce(anyBad, maxOp<label>());
    if (anyBad || hMax - hMin > 1e-6*hMax)
    {
        FatalErrorInFunction
            << "the mesh is not uniform and cubic where the markers are: the kernel "
            << "conserves force and torque only on cells dx = dy = dz of one size. ";
        if (bad >= 0)
        {
            FatalError
                << "Cell " << bad << " at " << C[bad] << " has size " << badSize << ". ";
        }
        FatalError
            << "Cell sizes near the markers range from " << hMin << " to " << hMax
            << "; use a uniform blockMesh with cubic cells (erosim case does)."
            << exit(FatalError);
    }
    // The lattice from the whole box: dx = span/n is exact to the written points' precision,
    // where a single cell's size carries their round-off into every index
    for (direction d = 0; d < 3; ++d)
    {
        nCells_[d] = label(std::floor(meshBox.span()[d]/hMin + 0.5));
    }
    dx_ = meshBox.span().x()/nCells_.x();

    // Lattice indices of the region's cells
    Vector<label> lo_(labelMax, labelMax, labelMax), hi_(-1, -1, -1);
    List<Vector<label>> ijk(cells.size());
    forAll(cells, i)
    {
        const vector xi((C[cells[i]] - origin_)/dx_ - 0.5*vector::one);
        for (direction d = 0; d < 3; ++d)
        {
            const label k = label(std::floor(xi[d] + 0.5));
            if (mag(xi[d] - k) > 1e-4)
            {
                FatalErrorInFunction
                    << "cell centre " << C[cells[i]] << " is not on the lattice of "
                    << "spacing " << dx_ << " from " << origin_
                    << ": the mesh must be one uniform block" << exit(FatalError);
            }
            ijk[i][d] = k;
            lo_[d] = min(lo_[d], k);
            hi_[d] = max(hi_[d], k);
        }
    }
    boxMin_ = cells.empty() ? Vector<label>(0, 0, 0) : lo_;
    for (direction d = 0; d < 3; ++d)
    {
        boxSize_[d] = cells.empty() ? 0 : hi_[d] - lo_[d] + 1;
    }
    localIndex_.setSize(boxSize_.x()*boxSize_.y()*boxSize_.z());
    localIndex_ = -1;
    forAll(cells, i)
    {
        const Vector<label> r(ijk[i] - boxMin_);
        localIndex_[r.x() + boxSize_.x()*(r.y() + boxSize_.y()*r.z())] = cells[i];
    }
    checkedBox_ = boundBox(lo + vector::one*margin/3, hi - vector::one*margin/3);
    Info<< name_ << ": uniform cubic mesh near the markers, dx = " << dx_
        << ", lattice " << nCells_ << endl;
}


void Foam::fv::immersedBoundaryForce::buildStencils(const vectorField& X)
{
    const label n = X.size();
    stencilStart_.setSize(n + 1);
    DynamicList<label> cells(27*n/Pstream::nProcs() + 64);
    DynamicList<scalar> weights(27*n/Pstream::nProcs() + 64);
    scalar w[3][4];
    label idx[3][4];
    forAll(X, l)
    {
        stencilStart_[l] = cells.size();
        if (!active_[l] || localIndex_.empty()) continue;
        const vector xi((X[l] - origin_)/dx_);
        for (direction d = 0; d < 3; ++d)
        {
            const label m = label(std::floor(xi[d] - 0.5));
            for (label a = 0; a < 4; ++a)
            {
                label i = m - 1 + a;
                w[d][a] = kernel(i + 0.5 - xi[d]);
                if (periodic_[d])
                {
                    i = ((i % nCells_[d]) + nCells_[d]) % nCells_[d];
                }
                i -= boxMin_[d];
                idx[d][a] = (i >= 0 && i < boxSize_[d]) ? i : -1;
            }
        }
        for (label c = 0; c < 4; ++c)
        {
            if (idx[2][c] < 0 || w[2][c] == 0) continue;
            for (label b = 0; b < 4; ++b)
            {
                if (idx[1][b] < 0 || w[1][b] == 0) continue;
                for (label a = 0; a < 4; ++a)
                {
                    if (idx[0][a] < 0 || w[0][a] == 0) continue;
                    const label celli = localIndex_
                    [
                        idx[0][a] + boxSize_.x()*(idx[1][b] + boxSize_.y()*idx[2][c])
                    ];
                    if (celli >= 0)
                    {
                        cells.append(celli);
                        weights.append(w[0][a]*w[1][b]*w[2][c]);
                    }
                }
            }
        }
    }
    stencilStart_[n] = cells.size();
    stencilCell_.transfer(cells);
    stencilWeight_.transfer(weights);
}


template<class Type>
Foam::tmp<Foam::Field<Type>> Foam::fv::immersedBoundaryForce::interpolate
(
    const Field<Type>& cellValues
) const
{
    // (3.37): U_l = sum_ijk u_ijk delta(x_ijk - X_l) dV_e, weight = delta dV_e
    tmp<Field<Type>> tU(new Field<Type>(X0_.size(), Zero));
    Field<Type>& U = tU.ref();
    forAll(U, l)
    {
        for (label s = stencilStart_[l]; s < stencilStart_[l + 1]; ++s)
        {
            U[l] += stencilWeight_[s]*cellValues[stencilCell_[s]];
        }
    }
    Pstream::listCombineGather(U, plusEqOp<Type>());
    Pstream::listCombineScatter(U);
    return tU;
}


void Foam::fv::immersedBoundaryForce::sendForces(const bool final, const scalar time)
{
    ibm::payloadWriter out;
    const vectorField mean(windowForce_/max(windowTime_, VSMALL));
    out.put(int32_t(mean.size()));
    out.put(int32_t(stepInWindow_));
    out.put(int32_t(final));  // 1: the last window, BYE follows
    out.put(int32_t(0));
    out.put(double(time));
    out.put(double(windowTime_));
    out.put(vector(sum(mean)));
    out.put(double(windowResidual_));
    out.put(mean);
    channel_->send(ibm::FORCES, out.bytes());
}


void Foam::fv::immersedBoundaryForce::spread
(
    const vectorField& markerForce,
    vectorField& cellForce
) const
{
    // (3.39): f_ijk = sum_l F_l delta(x_ijk - X_l) dV_l, delta = weight/dx^3
    const scalar rdV = 1.0/(dx_*dx_*dx_);
    forAll(markerForce, l)
    {
        const vector Fl(markerForce[l]*dVm_[l]*rdV);
        for (label s = stencilStart_[l]; s < stencilStart_[l + 1]; ++s)
        {
            cellForce[stencilCell_[s]] += stencilWeight_[s]*Fl;
        }
    }
}


// * * * * * * * * * * * * * * * * Constructors  * * * * * * * * * * * * * * //

Foam::fv::immersedBoundaryForce::immersedBoundaryForce
(
    const word& sourceName,
    const word& modelType,
    const dictionary& dict,
    const fvMesh& mesh
)
:
    option(sourceName, modelType, dict, mesh),
    nIterations_(3),
    markerSource_("file"),
    markerFile_(),
    periodic_(1, 1, 0),
    computeResidual_(true),
    exactPredictor_(true),
    windowStart_(0),
    windowSteps_(1),
    origin_(Zero),
    dx_(-1),
    nCells_(0, 0, 0),
    boxMin_(0, 0, 0),
    boxSize_(0, 0, 0),
    lastTimeIndex_(-1),
    stepInWindow_(0),
    windowTime_(0),
    stepResidual_(0),
    windowResidual_(0)
{
    read(dict);
    if (fieldNames_.size() != 1)
    {
        FatalIOErrorInFunction(dict)
            << "fields: expected the velocity field only, e.g. (U)" << exit(FatalIOError);
    }
    applied_.setSize(fieldNames_.size(), false);

    if (markerSource_ == "file")
    {
        readMarkerFile();
    }
    else if (markerSource_ == "coupler")
    {
        if (Pstream::master())
        {
            channel_ = ibm::couplerChannel::New(coeffs_.subDict("coupling"));
            ibm::payloadWriter hello;
            hello.put(int32_t(1));
            hello.put(int32_t(Pstream::nProcs()));
            hello.put(double(mesh_.time().value()));
            hello.putText(std::string(name_));
            channel_->send(ibm::HELLO, hello.bytes());
            std::vector<char> reply;
            const uint32_t kind = channel_->receive(reply);
            if (kind != ibm::HELLO)
            {
                channel_->fail
                (
                    std::string("expected HELLO from the coupler, received ")
                  + ibm::kindName(kind)
                );
            }
        }
    }
    else
    {
        FatalIOErrorInFunction(dict)
            << "markerSource '" << markerSource_ << "': expected file or coupler"
            << exit(FatalIOError);
    }

    if (Pstream::master())
    {
        const fileName dir(mesh_.time().globalPath()/"postProcessing"/name_);
        mkDir(dir);
        // A continued run (start time > 0) starts its own file, so that what the earlier run
        // wrote is kept: forces_<startTime>.dat (coupler.foam.read_ibm_forces joins them).
        const Time& runTime = mesh_.time();
        const word file
        (
            runTime.value() > 0
          ? word("forces_" + runTime.timeName() + ".dat")
          : word("forces.dat")
        );
        forceFile_.reset(new OFstream(dir/file));
        forceFile_()
            << "# time  Fx Fy Fz (force of the fluid on the body, per unit density)"
            << "  residual max|U_l - U_target|  active_markers" << endl;
    }
    Info<< name_ << ": " << nIterations_ << " multidirect iterations, markers from "
        << markerSource_ << endl;
}


Foam::fv::immersedBoundaryForce::~immersedBoundaryForce()
{
    if (Pstream::master() && channel_.valid() && markerSource_ == "coupler")
    {
        // Close the last step; send its window if complete, then say goodbye
        if (stepForce_.size() == windowForce_.size() && lastTimeIndex_ >= 0)
        {
            const scalar dt = mesh_.time().deltaTValue();
            windowForce_ += stepForce_*dt;
            windowTime_ += dt;
            windowResidual_ = max(windowResidual_, stepResidual_);
            ++stepInWindow_;
            if (stepInWindow_ >= windowSteps_)
            {
                sendForces(true, mesh_.time().value());
            }
        }
        channel_->send(ibm::BYE, std::vector<char>());
    }
    else if (Pstream::master() && channel_.valid())
    {
        channel_->send(ibm::BYE, std::vector<char>());
    }
}


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

void Foam::fv::immersedBoundaryForce::constrain
(
    fvMatrix<vector>& eqn,
    const label fieldi
)
{
    beginStep();

    const label nM = X0_.size();
    label nActive = 0;
    forAll(active_, l) { nActive += (active_[l] != 0); }
    stepForce_.setSize(nM);
    stepForce_ = Zero;
    stepResidual_ = 0;
    if (nActive == 0)
    {
        return;
    }

    volVectorField& U = const_cast<volVectorField&>(eqn.psi());
    const vectorField Usave(U.primitiveField());
    const scalar dt = mesh_.time().deltaTValue();

    // 1. predicted velocity without the IBM force (u* of 3.32)
    vectorField Ustar;
    const volScalarField& p = mesh_.lookupObject<volScalarField>("p");
    if (exactPredictor_)
    {
        fvVectorMatrix predictor(eqn);
        solve(predictor == -fvc::grad(p));
        Ustar = U.primitiveField();
    }
    else
    {
        const scalarField rA(1.0/eqn.A()().primitiveField());
        Ustar = (eqn.H()().primitiveField() - fvc::grad(p)().primitiveField())*rA;
    }

    const vectorField X(positions());
    checkLattice(X);
    buildStencils(X);

    // 2. multidirect iterations (3.37-3.40): F_l = (U_l - U_l*)/dt, u* += dt f
    vectorField du(mesh_.nCells(), Zero);
    vectorField Fm(nM, Zero);
    vectorField dF(nM, Zero);
    for (label s = 0; s < nIterations_; ++s)
    {
        const vectorField Ul(interpolate(Ustar));
        forAll(dF, l)
        {
            dF[l] = active_[l] ? (Um_[l] - Ul[l])/dt : Zero;
        }
        Fm += dF;
        vectorField df(mesh_.nCells(), Zero);
        spread(dF, df);
        du += dt*df;
        Ustar += dt*df;
    }
    if (computeResidual_)
    {
        const vectorField Ul(interpolate(Ustar));
        forAll(Ul, l)
        {
            if (active_[l])
            {
                stepResidual_ = max(stepResidual_, mag(Um_[l] - Ul[l]));
            }
        }
    }

    // 3. the source that makes the implicit predictor give u* + du exactly: A du / V
    //    (with the matrix's own coupling across cyclic and processor patches), and
    //    the row sums A 1 / V that weigh each marker's share of it
    auto product = [&](const vectorField& x)
    {
        U.primitiveFieldRef() = x;
        U.correctBoundaryConditions();
        return vectorField((eqn & U)().primitiveField());
    };
    const vectorField b0(product(vectorField(mesh_.nCells(), Zero)));
    const vectorField source(product(du) - b0);
    const vectorField rowSum(product(vectorField(mesh_.nCells(), vector::one)) - b0);
    U.primitiveFieldRef() = Usave;
    U.correctBoundaryConditions();
    eqn.source() += mesh_.V().field()*source;

    // Reaction: the force of the fluid on the body, per marker. Marker l adds
    // dt F_l dV_l w_lc / dx^3 to du_c, whose share of sum(A du) is that times the
    // row sum (A 1)_c V_c, with V_c = dx^3 (for backward time stepping about 1.5/dt).
    const vectorField rowSumAtMarker(interpolate(rowSum));
    forAll(stepForce_, l)
    {
        stepForce_[l] = -dt*dVm_[l]*cmptMultiply(Fm[l], rowSumAtMarker[l]);
    }
    const vector total(sum(stepForce_));
    if (Pstream::master())
    {
        forceFile_()
            << mesh_.time().value() << tab << total.x() << tab << total.y() << tab
            << total.z() << tab << stepResidual_ << tab << nActive << endl;
    }
    Info<< name_ << ": " << nActive << " markers, force on body " << total
        << ", no-slip residual " << stepResidual_ << endl;
}


bool Foam::fv::immersedBoundaryForce::read(const dictionary& dict)
{
    if (!option::read(dict))
    {
        return false;
    }
    coeffs_.readEntry("fields", fieldNames_);
    nIterations_ = coeffs_.getOrDefault<label>("nIterations", 3);
    if (nIterations_ < 1)
    {
        FatalIOErrorInFunction(coeffs_)
            << "nIterations " << nIterations_ << ": expected at least 1"
            << exit(FatalIOError);
    }
    markerSource_ = coeffs_.get<word>("markerSource");
    if (markerSource_ == "file")
    {
        markerFile_ = coeffs_.get<fileName>("markerFile");
    }
    periodic_ = coeffs_.getOrDefault<Vector<label>>("periodic", Vector<label>(1, 1, 0));
    computeResidual_ = coeffs_.getOrDefault<bool>("residual", true);
    const word predictor(coeffs_.getOrDefault<word>("predictor", "solve"));
    if (predictor != "solve" && predictor != "jacobi")
    {
        FatalIOErrorInFunction(coeffs_)
            << "predictor '" << predictor << "': expected solve (the momentum predictor "
            << "without the IBM force, exact) or jacobi (one Jacobi sweep, cheaper)"
            << exit(FatalIOError);
    }
    exactPredictor_ = (predictor == "solve");
    return true;
}


// ************************************************************************* //

    <root BTCPP_format="4">
       <BehaviorTree>
          <TryCatch>
            <FailThenSucceed/>
            <TestA/>  <!-- catch -->
          </TryCatch>
       </BehaviorTree>
    </root>
